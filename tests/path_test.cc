#include "pchekov/path.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "pchekov/error.h"

namespace pchekov {
namespace {

Eigen::VectorXd Vec(std::initializer_list<double> values) {
  Eigen::VectorXd v(values.size());
  int i = 0;
  for (double x : values) v[i++] = x;
  return v;
}

Path RandomPath(int points, int dof, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Path path;
  for (int k = 0; k < points; ++k) {
    Eigen::VectorXd q(dof);
    for (int i = 0; i < dof; ++i) q[i] = u(rng);
    path.push_back(q);
  }
  return path;
}

TEST(Path, LengthSumsSegmentNorms) {
  const Path path = {Vec({0, 0}), Vec({3, 4}), Vec({3, 5})};
  EXPECT_DOUBLE_EQ(PathLength(path), 6.0);
  EXPECT_DOUBLE_EQ(PathLength({Vec({1, 2})}), 0.0);
}

TEST(Path, ResampleKeepsEndsAndSpacesEvenly) {
  const Path path = RandomPath(7, 3, 1);
  for (int count : {2, 3, 10, 41}) {
    const Path r = Resample(path, count);
    ASSERT_EQ(static_cast<int>(r.size()), count);
    // ends are bitwise the input's ends
    EXPECT_TRUE((r.front().array() == path.front().array()).all());
    EXPECT_TRUE((r.back().array() == path.back().array()).all());
  }
  // a path made of collinear pieces: the resampled points are evenly spaced along it
  const Path line = {Vec({0, 0}), Vec({0.3, 0.6}), Vec({1, 2})};
  const Path r = Resample(line, 11);
  for (int k = 0; k + 1 < 11; ++k) {
    EXPECT_NEAR((r[k + 1] - r[k]).norm(), PathLength(line) / 10, 1e-12) << k;
  }
  // on a bent path, each resampled point sits at the expected arc length on the input
  const Path bent = {Vec({0, 0}), Vec({1, 0}), Vec({1, 1})};
  const Path rb = Resample(bent, 5);
  EXPECT_NEAR((rb[1] - Vec({0.5, 0})).norm(), 0, 1e-12);
  EXPECT_NEAR((rb[2] - Vec({1, 0})).norm(), 0, 1e-12);
  EXPECT_NEAR((rb[3] - Vec({1, 0.5})).norm(), 0, 1e-12);
  // a zero-length path resamples to copies of its point
  const Path still = Resample({Vec({1, 2}), Vec({1, 2})}, 4);
  for (const auto& q : still) EXPECT_EQ(q, Vec({1, 2}));
}

TEST(Path, SplineInterpolatesKnotsWithZeroEndVelocities) {
  const Path path = RandomPath(9, 4, 2);
  const double dt = 0.3;
  const Trajectory traj = TimeParameterize(path, dt);
  ASSERT_EQ(traj.size(), 9);
  EXPECT_DOUBLE_EQ(traj.duration(), 8 * dt);
  EXPECT_TRUE(traj.qd.front().isZero(0));
  EXPECT_TRUE(traj.qd.back().isZero(0));
  for (int k = 0; k < traj.size(); ++k) {
    const TrajectoryPoint p = Sample(traj, k * dt);
    EXPECT_LT((p.q - path[k]).norm(), 1e-12) << k;
    EXPECT_LT((p.qd - traj.qd[k]).norm(), 1e-10) << k;
    EXPECT_LT((p.qdd - traj.qdd[k]).norm(), 1e-9) << k;
  }
}

TEST(Path, SplineIsC2AtInteriorKnots) {
  const Path path = RandomPath(8, 3, 3);
  const double dt = 0.2;
  const Trajectory traj = TimeParameterize(path, dt);
  for (int k = 1; k + 1 < traj.size(); ++k) {
    const double eps = 1e-9;
    const TrajectoryPoint left = Sample(traj, k * dt - eps);
    const TrajectoryPoint right = Sample(traj, k * dt + eps);
    EXPECT_LT((left.q - right.q).norm(), 1e-7) << k;
    EXPECT_LT((left.qd - right.qd).norm(), 1e-6) << k;
    EXPECT_LT((left.qdd - right.qdd).norm(), 1e-5) << k;
    // the accelerations from the two pieces' formulas at the knot itself agree too
    const Eigen::VectorXd dq_left = path[k] - path[k - 1];
    const Eigen::VectorXd acc_left =
        -6.0 / (dt * dt) * dq_left + (2.0 * traj.qd[k - 1] + 4.0 * traj.qd[k]) / dt;
    EXPECT_LT((acc_left - traj.qdd[k]).norm(), 1e-9) << k;
  }
}

TEST(Path, SampleDerivativesMatchFiniteDifferences) {
  const Path path = RandomPath(6, 3, 4);
  const Trajectory traj = TimeParameterize(path, 0.25);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.01, traj.duration() - 0.01);
  const double h = 1e-5;
  for (int k = 0; k < 50; ++k) {
    const double t = u(rng);
    const TrajectoryPoint p = Sample(traj, t);
    const TrajectoryPoint a = Sample(traj, t + h), b = Sample(traj, t - h);
    // skip samples whose stencil straddles a knot (qdd is continuous but qddd jumps there)
    const double phase = std::fmod(t, traj.dt);
    if (phase < 2 * h || phase > traj.dt - 2 * h) continue;
    EXPECT_LT((p.qd - (a.q - b.q) / (2 * h)).norm(), 1e-6) << t;
    EXPECT_LT((p.qdd - (a.qd - b.qd) / (2 * h)).norm(), 1e-5) << t;
  }
  // t is clamped to [0, duration]
  EXPECT_LT((Sample(traj, -1).q - path.front()).norm(), 1e-12);
  EXPECT_LT((Sample(traj, 100).q - path.back()).norm(), 1e-12);
  EXPECT_TRUE(Sample(traj, 100).qd.isZero(1e-12));
}

TEST(Path, EvenlySpacedStraightPathHasExpectedVelocities) {
  // q_k = k * step along a direction: interior velocities solve v_{k-1} + 4 v_k + v_{k+1} = 6 c
  // with c = step / dt, so far from the ends they approach c
  const Eigen::VectorXd dir = Vec({1.0, -0.5, 0.25});
  const double dt = 0.1;
  Path path;
  for (int k = 0; k < 41; ++k) path.push_back(0.02 * k * dir);
  const Trajectory traj = TimeParameterize(path, dt);
  const Eigen::VectorXd v = 0.02 / dt * dir;
  EXPECT_LT((traj.qd[20] - v).norm(), 1e-9);
  EXPECT_LT(traj.qdd[20].norm(), 1e-7);
  // and exactly: with 3 knots the middle velocity is 3 (q2 - q0) / (4 dt) = 1.5 c
  const Trajectory three = TimeParameterize({path[0], path[1], path[2]}, dt);
  EXPECT_LT((three.qd[1] - 1.5 * v).norm(), 1e-12);
  // two knots: the cubic from rest to rest, peak velocity 1.5 (q1 - q0) / dt at the middle
  const Trajectory two = TimeParameterize({path[0], path[1]}, dt);
  EXPECT_LT((Sample(two, 0.5 * dt).qd - 1.5 * v).norm(), 1e-12);
  EXPECT_LT((two.qdd[0] - 6 * v / dt).norm(), 1e-9);
}

TEST(Path, CheckTrajectoryNamesTheCallerAndWhatIsWrong) {
  const Trajectory good = TimeParameterize({Eigen::VectorXd::Zero(3), Eigen::VectorXd::Ones(3)}, 0.1);
  EXPECT_NO_THROW(CheckTrajectory(good, 3, "Plan"));
  auto message = [](const Trajectory& t, int dof) {
    try {
      CheckTrajectory(t, dof, "Plan");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(message(good, 4).rfind("Plan: trajectory waypoint 0 has 3 positions", 0), 0u);
  Trajectory one = good;
  one.q.resize(1);
  EXPECT_EQ(message(one, 3), "Plan: trajectory has 1 waypoints, needs at least 2");
  Trajectory bad_dt = good;
  bad_dt.dt = 0;
  EXPECT_EQ(message(bad_dt, 3), "Plan: trajectory dt = 0 s must be finite and > 0");
  Trajectory no_qdd = good;
  no_qdd.qdd.clear();
  EXPECT_EQ(message(no_qdd, 3), "Plan: trajectory has 2 positions but 2 velocities and 0 accelerations");
  Trajectory nan_qd = good;
  nan_qd.qd[1][2] = NAN;
  EXPECT_NE(message(nan_qd, 3).find("waypoint 1"), std::string::npos);
}

TEST(Path, BadInputThrows) {
  EXPECT_THROW(Resample({Vec({0, 0})}, 5), Error);
  EXPECT_THROW(Resample({}, 5), Error);
  EXPECT_THROW(Resample({Vec({0, 0}), Vec({1, 1})}, 1), Error);
  EXPECT_THROW(Resample({Vec({0, 0}), Vec({1, 1, 1})}, 3), Error);
  EXPECT_THROW(TimeParameterize({Vec({0, 0})}, 0.1), Error);
  EXPECT_THROW(TimeParameterize({Vec({0, 0}), Vec({1, 1})}, 0.0), Error);
  EXPECT_THROW(TimeParameterize({Vec({0, 0}), Vec({1, 1})}, -0.1), Error);
  EXPECT_THROW(TimeParameterize({Vec({0, 0}), Vec({1})}, 0.1), Error);
  EXPECT_THROW(TimeParameterize({Vec({0, NAN}), Vec({1, 1})}, 0.1), Error);
  EXPECT_THROW(Sample(Trajectory{}, 0.0), Error);
  Trajectory broken = TimeParameterize({Vec({0, 0}), Vec({1, 1})}, 0.1);
  broken.qd.pop_back();
  EXPECT_THROW(Sample(broken, 0.0), Error);
}

}  // namespace
}  // namespace pchekov
