#include "pchekov/path.h"

#include <spdlog/fmt/fmt.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "pchekov/error.h"

namespace pchekov {
namespace {

// throws unless the path has >= 2 finite configurations of one size
void CheckPath(const Path& path, const std::string& function) {
  if (path.size() < 2) {
    throw Error(
        fmt::format("{}: path needs at least 2 configurations, got {}", function, path.size()));
  }
  const Eigen::Index dof = path.front().size();
  if (dof == 0) throw Error(function + ": configuration 0 is empty");
  for (size_t k = 0; k < path.size(); ++k) {
    if (path[k].size() != dof) {
      throw Error(fmt::format("{}: configuration {} has size {}, expected {}", function, k,
                              path[k].size(), dof));
    }
    if (!path[k].allFinite()) {
      throw Error(fmt::format("{}: configuration {} is not finite", function, k));
    }
  }
}

// cubic hermite basis on [0, 1] and its first two derivatives with respect to u
struct Hermite {
  double h00, h10, h01, h11;
};
Hermite Basis(double u) {
  const double u2 = u * u, u3 = u2 * u;
  return {2 * u3 - 3 * u2 + 1, u3 - 2 * u2 + u, -2 * u3 + 3 * u2, u3 - u2};
}
Hermite BasisD1(double u) {
  const double u2 = u * u;
  return {6 * u2 - 6 * u, 3 * u2 - 4 * u + 1, -6 * u2 + 6 * u, 3 * u2 - 2 * u};
}
Hermite BasisD2(double u) { return {12 * u - 6, 6 * u - 4, -12 * u + 6, 6 * u - 2}; }

}  // namespace

void CheckTrajectory(const Trajectory& trajectory, int dof, const std::string& caller) {
  const int T = trajectory.size();
  if (T < 2) {
    throw Error(fmt::format("{}: trajectory has {} waypoints, needs at least 2", caller, T));
  }
  if (!(trajectory.dt > 0) || !std::isfinite(trajectory.dt)) {
    throw Error(fmt::format("{}: trajectory dt = {:g} s must be finite and > 0", caller,
                            trajectory.dt));
  }
  if (static_cast<int>(trajectory.qd.size()) != T || static_cast<int>(trajectory.qdd.size()) != T) {
    throw Error(
        fmt::format("{}: trajectory has {} positions but {} velocities and {} accelerations",
                    caller, T, trajectory.qd.size(), trajectory.qdd.size()));
  }
  for (int t = 0; t < T; ++t) {
    const Eigen::VectorXd& q = trajectory.q[t];
    const Eigen::VectorXd& qd = trajectory.qd[t];
    if (q.size() != dof || qd.size() != dof || !q.allFinite() || !qd.allFinite()) {
      throw Error(fmt::format(
          "{}: trajectory waypoint {} has {} positions and {} velocities, expected {} finite "
          "values each",
          caller, t, q.size(), qd.size(), dof));
    }
  }
}

double PathLength(const Path& path) {
  double length = 0;
  for (size_t k = 1; k < path.size(); ++k) length += (path[k] - path[k - 1]).norm();
  return length;
}

Path Resample(const Path& path, int count) {
  CheckPath(path, "Resample");
  if (count < 2) throw Error(fmt::format("Resample: count must be >= 2, got {}", count));
  // cumulative arc length at each input configuration
  std::vector<double> s(path.size(), 0.0);
  for (size_t k = 1; k < path.size(); ++k) s[k] = s[k - 1] + (path[k] - path[k - 1]).norm();
  const double total = s.back();

  Path out;
  out.reserve(count);
  out.push_back(path.front());
  size_t seg = 0;
  for (int j = 1; j < count - 1; ++j) {
    if (total <= 0) {
      out.push_back(path.front());
      continue;
    }
    const double target = total * j / (count - 1);
    while (seg + 2 < path.size() && s[seg + 1] < target) ++seg;
    const double len = s[seg + 1] - s[seg];
    const double w = len > 0 ? std::clamp((target - s[seg]) / len, 0.0, 1.0) : 0.0;
    out.push_back(path[seg] + w * (path[seg + 1] - path[seg]));
  }
  out.push_back(path.back());
  return out;
}

Trajectory TimeParameterize(const Path& q, double dt) {
  CheckPath(q, "TimeParameterize");
  if (!(dt > 0) || !std::isfinite(dt)) {
    throw Error(fmt::format("TimeParameterize: dt must be finite and > 0 s, got {:g}", dt));
  }
  const int n = static_cast<int>(q.size());
  const Eigen::Index dof = q.front().size();
  Trajectory traj;
  traj.dt = dt;
  traj.q = q;
  traj.qd.assign(n, Eigen::VectorXd::Zero(dof));
  traj.qdd.assign(n, Eigen::VectorXd::Zero(dof));

  // knot velocities of the clamped spline with uniform spacing:
  // v_{k-1} + 4 v_k + v_{k+1} = 3 (q_{k+1} - q_{k-1}) / dt, v_0 = v_{n-1} = 0 (thomas algorithm)
  const int m = n - 2;  // unknowns v_1..v_{n-2}
  if (m > 0) {
    std::vector<double> c(m);           // modified super-diagonal
    std::vector<Eigen::VectorXd> d(m);  // modified right-hand side
    for (int k = 0; k < m; ++k) {
      const Eigen::VectorXd rhs = 3.0 / dt * (q[k + 2] - q[k]);
      const double denom = k == 0 ? 4.0 : 4.0 - c[k - 1];
      c[k] = 1.0 / denom;
      d[k] = k == 0 ? Eigen::VectorXd(rhs / denom) : Eigen::VectorXd((rhs - d[k - 1]) / denom);
    }
    traj.qd[m] = d[m - 1];
    for (int k = m - 2; k >= 0; --k) traj.qd[k + 1] = d[k] - c[k] * traj.qd[k + 2];
  }

  // knot accelerations: the left end of each piece, and the right end of the last one
  for (int k = 0; k + 1 < n; ++k) {
    const Eigen::VectorXd dq = q[k + 1] - q[k];
    traj.qdd[k] = 6.0 / (dt * dt) * dq - (4.0 * traj.qd[k] + 2.0 * traj.qd[k + 1]) / dt;
  }
  const Eigen::VectorXd dq_last = q[n - 1] - q[n - 2];
  traj.qdd[n - 1] = -6.0 / (dt * dt) * dq_last + (2.0 * traj.qd[n - 2] + 4.0 * traj.qd[n - 1]) / dt;
  return traj;
}

TrajectoryPoint Sample(const Trajectory& trajectory, double t) {
  const int n = trajectory.size();
  if (n < 1) throw Error("Sample: trajectory is empty");
  if (static_cast<int>(trajectory.qd.size()) != n || static_cast<int>(trajectory.qdd.size()) != n) {
    throw Error(
        fmt::format("Sample: trajectory has {} positions but {} velocities and {} accelerations", n,
                    trajectory.qd.size(), trajectory.qdd.size()));
  }
  if (n == 1) return {trajectory.q[0], trajectory.qd[0], trajectory.qdd[0]};
  const double dt = trajectory.dt;
  if (!(dt > 0) || !std::isfinite(dt)) {
    throw Error(fmt::format("Sample: trajectory dt must be finite and > 0 s, got {:g}", dt));
  }
  if (std::isnan(t)) throw Error("Sample: t is NaN");
  t = std::clamp(t, 0.0, trajectory.duration());
  const int k = std::min(static_cast<int>(std::floor(t / dt)), n - 2);
  const double u = std::clamp((t - k * dt) / dt, 0.0, 1.0);
  const Eigen::VectorXd& q0 = trajectory.q[k];
  const Eigen::VectorXd& q1 = trajectory.q[k + 1];
  const Eigen::VectorXd& v0 = trajectory.qd[k];
  const Eigen::VectorXd& v1 = trajectory.qd[k + 1];
  const Hermite b = Basis(u), b1 = BasisD1(u), b2 = BasisD2(u);
  TrajectoryPoint p;
  p.q = b.h00 * q0 + b.h10 * dt * v0 + b.h01 * q1 + b.h11 * dt * v1;
  p.qd = (b1.h00 * q0 + b1.h01 * q1) / dt + b1.h10 * v0 + b1.h11 * v1;
  p.qdd = (b2.h00 * q0 + b2.h01 * q1) / (dt * dt) + (b2.h10 * v0 + b2.h11 * v1) / dt;
  return p;
}

}  // namespace pchekov
