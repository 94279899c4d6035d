#include "pchekov/time_scaling.h"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "pchekov/error.h"

namespace pchekov {
namespace {

// Largest x = 1/k in (0, 1] with b x + a x^2 <= c (a, b >= 0, c > 0).
double LargestSlowdownInverse(double a, double b, double c) {
  if (a + b <= c) return 1.0;
  if (a <= 0) return c / b;
  return (-b + std::sqrt(b * b + 4 * a * c)) / (2 * a);
}

}  // namespace

TorqueSplit ArmTorques(const Robot& robot, mjData* d, const Eigen::VectorXd& q,
                       const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd) {
  const mjModel* m = robot.model();
  const int dof = robot.dof();
  const std::vector<int>& adr = robot.dof_address();
  mju_copy(d->qpos, robot.home_qpos().data(), m->nq);
  robot.SetArm(d, q);
  mju_zero(d->qvel, m->nv);
  mj_kinematics(m, d);
  mj_comPos(m, d);
  mj_crb(m, d);

  // at rest: gravity and springs
  mj_comVel(m, d);
  mj_passive(m, d);
  mj_rne(m, d, 0, d->qfrc_bias);
  TorqueSplit split;
  split.hold.resize(dof);
  Eigen::VectorXd rest_bias(dof), rest_passive(dof);
  for (int i = 0; i < dof; ++i) {
    rest_bias[i] = d->qfrc_bias[adr[i]];
    rest_passive[i] = d->qfrc_passive[adr[i]];
    split.hold[i] = rest_bias[i] - rest_passive[i];
  }

  // moving: Coriolis and damping (the controller cancels bias - passive)
  for (int i = 0; i < dof; ++i) d->qvel[adr[i]] = qd[i];
  mj_comVel(m, d);
  mj_passive(m, d);
  mj_rne(m, d, 0, d->qfrc_bias);
  std::vector<mjtNum> a(m->nv, 0.0), Ma(m->nv, 0.0);
  for (int i = 0; i < dof; ++i) a[adr[i]] = qdd[i];
  mj_mulM(m, d, Ma.data(), a.data());
  split.damping.resize(dof);
  split.dynamic.resize(dof);
  for (int i = 0; i < dof; ++i) {
    const int v = adr[i];
    split.damping[i] = rest_passive[i] - d->qfrc_passive[v];
    split.dynamic[i] = Ma[v] + m->opt.timestep * m->dof_damping[v] * qdd[i] +
                       (d->qfrc_bias[v] - rest_bias[i]);
  }
  return split;
}

double TorqueFeasibleDt(const Robot& robot, const Trajectory& trajectory, double fraction) {
  if (!(fraction > 0 && fraction <= 1)) {
    throw Error(fmt::format("TorqueFeasibleDt: fraction must be in (0, 1], got {:g}", fraction));
  }
  const int T = trajectory.size();
  if (T < 2 || static_cast<int>(trajectory.qd.size()) != T ||
      static_cast<int>(trajectory.qdd.size()) != T || !(trajectory.dt > 0)) {
    throw Error("TorqueFeasibleDt: the trajectory needs >= 2 waypoints with q, qd, qdd and dt > 0");
  }
  const Eigen::VectorXd& limit = robot.torque_limits();
  DataPtr d = robot.MakeData();
  double x = 1.0;  // 1 / slowdown
  bool warned = false;
  for (int p = 0; p < 2 * T - 1; ++p) {
    const TrajectoryPoint point = Sample(trajectory, 0.5 * p * trajectory.dt);
    const TorqueSplit tau = ArmTorques(robot, d.get(), point.q, point.qd, point.qdd);
    for (int i = 0; i < robot.dof(); ++i) {
      if (!std::isfinite(limit[i])) continue;
      const double left = limit[i] - std::abs(tau.hold[i]);
      if (left <= 0) {
        if (!warned) {
          spdlog::warn("time scaling: holding {} against gravity needs {:.1f} N m of its {:.1f}",
                       robot.joint_names()[i], std::abs(tau.hold[i]), limit[i]);
        }
        warned = true;
        continue;
      }
      x = std::min(x, LargestSlowdownInverse(std::abs(tau.dynamic[i]), std::abs(tau.damping[i]),
                                             fraction * left));
    }
  }
  return trajectory.dt / x;
}

}  // namespace pchekov
