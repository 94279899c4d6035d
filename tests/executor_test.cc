#include "pchekov/executor.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <utility>
#include <vector>

#include "pchekov/collision.h"
#include "pchekov/error.h"
#include "pchekov/evaluation.h"
#include "test_util.h"

namespace pchekov {
namespace {

using test::SourcePath;

const Robot& Pole() {
  static const Robot robot = Robot::Load(SourcePath("scenes/tabletop_pole.xml"));
  return robot;
}

// home with shoulder joint s0 turned to `s0`
Eigen::VectorXd HomeWithS0(double s0) {
  Eigen::VectorXd q = Pole().HomeArm();
  q[0] = s0;
  return q;
}

// a rest-to-rest trajectory along the straight joint-space line a -> b
Trajectory Line(const Eigen::VectorXd& a, const Eigen::VectorXd& b, int waypoints, double dt) {
  return TimeParameterize(Resample({a, b}, waypoints), dt);
}

NoiseModel Noise(double position_std, double velocity_std, double psd, double camera_position,
                 double camera_orientation, double encoder = 0) {
  const int dof = Pole().dof();
  NoiseModel noise;
  noise.initial_position_std = Eigen::VectorXd::Constant(dof, position_std);
  noise.initial_velocity_std = Eigen::VectorXd::Constant(dof, velocity_std);
  noise.acceleration_psd = Eigen::VectorXd::Constant(dof, psd);
  noise.camera_position_std = camera_position;
  noise.camera_orientation_std = camera_orientation;
  noise.encoder_std = encoder;
  return noise;
}

NoiseModel ZeroNoise() { return Noise(0, 0, 0, 0, 0); }

// an LQG controller and filter built here, independently of ComputeLqgMp: a constant PD gain
// u = -kp dq - kd dqd and the Kalman filter of the double integrator with end-effector
// observations (Jacobians at the nominal waypoints)
LqgResult HandLqg(const Robot& robot, const Trajectory& trajectory, const NoiseModel& noise,
                  double kp = 20, double kd = 8) {
  const int dof = robot.dof(), n = 2 * dof, T = trajectory.size();
  const bool encoders = noise.encoder_std > 0;
  const int m = encoders ? 6 + dof : 6;
  const double dt = trajectory.dt;
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(dof, dof);
  LqgResult lqg;
  lqg.dt = dt;
  lqg.A = Eigen::MatrixXd::Identity(n, n);
  lqg.A.topRightCorner(dof, dof) = dt * I;
  lqg.B.resize(n, dof);
  lqg.B << 0.5 * dt * dt * I, dt * I;
  lqg.M = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < dof; ++i) {
    const double s = noise.acceleration_psd[i];
    lqg.M(i, i) = s * dt * dt * dt / 3;
    lqg.M(i, dof + i) = lqg.M(dof + i, i) = s * dt * dt / 2;
    lqg.M(dof + i, dof + i) = s * dt;
  }
  Eigen::VectorXd nvar(m);
  nvar.head(3).setConstant(std::pow(std::max(noise.camera_position_std, 1e-3), 2));
  nvar.segment(3, 3).setConstant(std::pow(std::max(noise.camera_orientation_std, 1e-3), 2));
  if (encoders) nvar.tail(dof).setConstant(noise.encoder_std * noise.encoder_std);
  lqg.N = nvar.asDiagonal();
  DataPtr d = robot.MakeData();
  for (int t = 0; t < T; ++t) {
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(m, n);
    H.topLeftCorner(6, dof) = robot.EndEffectorJacobian(d.get(), trajectory.q[t]);
    if (encoders) H.bottomLeftCorner(dof, dof) = I;
    lqg.H.push_back(H);
  }
  Eigen::MatrixXd L(dof, n);
  L << -kp * I, -kd * I;
  lqg.L.assign(T - 1, L);
  Eigen::VectorXd p0(n);
  p0 << noise.initial_position_std.array().square().matrix(),
      noise.initial_velocity_std.array().square().matrix();
  Eigen::MatrixXd P = p0.asDiagonal();
  // a floor keeps the filter well posed when the noise is zero
  P += 1e-8 * Eigen::MatrixXd::Identity(n, n);
  lqg.P.push_back(P);
  lqg.K.push_back(Eigen::MatrixXd::Zero(n, m));
  for (int t = 1; t < T; ++t) {
    const Eigen::MatrixXd prior = lqg.A * P * lqg.A.transpose() + lqg.M;
    const Eigen::MatrixXd& H = lqg.H[t];
    const Eigen::MatrixXd S = H * prior * H.transpose() + lqg.N;
    const Eigen::MatrixXd K = prior * H.transpose() * S.inverse();
    P = (Eigen::MatrixXd::Identity(n, n) - K * H) * prior;
    P = 0.5 * (P + P.transpose()).eval();
    lqg.K.push_back(K);
    lqg.P.push_back(P);
  }
  lqg.R.assign(T, Eigen::MatrixXd::Zero(2 * n, 2 * n));
  return lqg;
}

LqgResult HandLqg(const Trajectory& trajectory, const NoiseModel& noise) {
  return HandLqg(Pole(), trajectory, noise);
}

// every recorded field of two runs agrees exactly
void ExpectSameRun(const ExecutionRun& a, const ExecutionRun& b) {
  EXPECT_EQ(a.index, b.index);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.collided, b.collided);
  EXPECT_EQ(a.first_collision_time, b.first_collision_time);
  EXPECT_EQ(a.first_collision_geoms, b.first_collision_geoms);
  EXPECT_EQ(a.collided_discrete, b.collided_discrete);
  EXPECT_EQ(a.colliding_waypoints, b.colliding_waypoints);
  EXPECT_EQ(a.max_position_error, b.max_position_error);
  EXPECT_EQ(a.max_end_effector_error, b.max_end_effector_error);
  EXPECT_EQ(a.saturated_steps, b.saturated_steps);
  EXPECT_EQ(a.end_time, b.end_time);
  EXPECT_EQ(a.warnings, b.warnings);
  ASSERT_EQ(a.end_effector_trace.size(), b.end_effector_trace.size());
  for (size_t i = 0; i < a.end_effector_trace.size(); ++i) {
    EXPECT_EQ(a.end_effector_trace[i], b.end_effector_trace[i]);
  }
  ASSERT_EQ(a.waypoint_deviation.size(), b.waypoint_deviation.size());
  for (size_t t = 0; t < a.waypoint_deviation.size(); ++t) {
    EXPECT_EQ(a.waypoint_deviation[t], b.waypoint_deviation[t]);
    EXPECT_EQ(a.waypoint_estimate[t], b.waypoint_estimate[t]);
  }
}

// --- statistics -----------------------------------------------------------------------------

TEST(ExecutorStats, RunSeedsAreDistinctAndDeterministic) {
  std::vector<std::uint64_t> seeds;
  for (int i = 0; i < 1000; ++i) seeds.push_back(RunSeed(7, i));
  EXPECT_EQ(RunSeed(7, 3), seeds[3]);
  std::sort(seeds.begin(), seeds.end());
  EXPECT_EQ(std::unique(seeds.begin(), seeds.end()), seeds.end());
  EXPECT_NE(RunSeed(7, 0), RunSeed(8, 0));
}

// --- dynamics -------------------------------------------------------------------------------

// the controller's torque (M a + bias - passive from mj_step1's quantities) is mj_inverse's
TEST(Executor, ComputedTorqueEqualsInverseDynamics) {
  const Robot& robot = Pole();
  const Trajectory nominal = Line(HomeWithS0(-0.3), HomeWithS0(0.0), 5, 0.2);
  const Executor executor(robot, nominal, ZeroNoise(), HandLqg(nominal, ZeroNoise()));
  const mjModel* m = executor.physics_model();
  DataPtr d = executor.MakeData();
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int v = 0; v < m->nv; ++v) d->qvel[v] = u(rng);
  for (int i = 0; i < robot.dof(); ++i) d->qpos[robot.qpos_address()[i]] += 0.3 * u(rng);
  mj_step1(m, d.get());
  Eigen::VectorXd a(m->nv), Ma(m->nv);
  for (int v = 0; v < m->nv; ++v) a[v] = 3 * u(rng);
  mj_mulM(m, d.get(), Ma.data(), a.data());
  Eigen::VectorXd tau(m->nv);
  for (int v = 0; v < m->nv; ++v) tau[v] = Ma[v] + d->qfrc_bias[v] - d->qfrc_passive[v];
  mju_copy(d->qacc, a.data(), m->nv);
  mj_inverse(m, d.get());
  for (int v = 0; v < m->nv; ++v) EXPECT_NEAR(tau[v], d->qfrc_inverse[v], 1e-9) << v;
}

// without noise the joint positions follow the spline exactly at every physics step, the
// velocity at waypoints lags by the backward difference's h/2 qdd, and nothing collides
TEST(Executor, ZeroNoiseTracksTheNominal) {
  const Robot& robot = Pole();
  const Trajectory nominal = Line(HomeWithS0(-0.3), HomeWithS0(0.1), 11, 0.13);
  ExecutionSettings settings;
  settings.runs = 2;
  // the filter's gains assume noise; the execution has none
  const LqgResult lqg = HandLqg(nominal, Noise(0.005, 0.005, 1e-3, 0.01, 0.05));
  const Executor executor(robot, nominal, ZeroNoise(), lqg, settings);
  EXPECT_EQ(executor.steps_per_waypoint(), 65);  // 0.13 s / 0.002 s
  EXPECT_NEAR(executor.physics_timestep(), 0.002, 1e-12);
  const ExecutionResult e = executor.RunBatch(nullptr, {1});
  ASSERT_EQ(e.runs.size(), 2u);
  double max_qdd = 0;
  for (const auto& qdd : nominal.qdd) max_qdd = std::max(max_qdd, qdd.cwiseAbs().maxCoeff());
  for (const ExecutionRun& r : e.runs) {
    EXPECT_FALSE(r.collided);
    EXPECT_FALSE(r.collided_discrete);
    EXPECT_LT(r.max_position_error, 1e-9);
    EXPECT_LT(r.max_end_effector_error, 1e-9);
    EXPECT_EQ(r.saturated_steps, 0);
    EXPECT_TRUE(r.warnings.empty());
    EXPECT_NEAR(r.end_time, nominal.duration(), 1e-12);
    ASSERT_EQ(r.waypoint_deviation.size(), 11u);
    for (int t = 0; t < 11; ++t) {
      EXPECT_LT(r.waypoint_deviation[t].head(7).cwiseAbs().maxCoeff(), 1e-9);
      EXPECT_LT(r.waypoint_deviation[t].tail(7).cwiseAbs().maxCoeff(), 0.001 * max_qdd + 1e-6);
      EXPECT_LT(r.waypoint_estimate[t].cwiseAbs().maxCoeff(), 1e-6);
    }
    // trace every dT / 4 from t = 0 to the end
    EXPECT_EQ(r.end_effector_trace.size(), 10u * 4 + 1);
  }
  // without noise a run's seed changes nothing: the second run is the first, but for its index
  // and seed
  ExecutionRun second = e.runs[1];
  EXPECT_NE(second.seed, e.runs[0].seed);
  second.index = e.runs[0].index;
  second.seed = e.runs[0].seed;
  ExpectSameRun(e.runs[0], second);
  EXPECT_EQ(e.continuous_collisions(), 0);
  EXPECT_TRUE(Evaluate(e, 0.1).satisfies_continuous);
  EXPECT_TRUE(Evaluate(e, 0.1).satisfies_discrete);
  EXPECT_NEAR(e.trace_dt, 0.13 / 4, 0.002);
}

// a waypoint spacing that is not a multiple of the model's timestep gets a smaller step
TEST(Executor, PhysicsStepDividesTheWaypointSpacing) {
  const Trajectory nominal = Line(HomeWithS0(-0.3), HomeWithS0(0.0), 4, 0.0513);
  const Executor executor(Pole(), nominal, ZeroNoise(), HandLqg(nominal, ZeroNoise()));
  EXPECT_EQ(executor.steps_per_waypoint(), 26);
  EXPECT_NEAR(executor.physics_timestep(), 0.0513 / 26, 1e-15);
  EXPECT_LE(executor.physics_timestep(), Pole().model()->opt.timestep);
}

// --- collisions -----------------------------------------------------------------------------

// s0 from 0.25 to 0.95 swings the forearm through the pole (free at both ends)
Trajectory ThroughPole() { return Line(HomeWithS0(0.25), HomeWithS0(0.95), 15, 0.1); }

TEST(Executor, APlanThroughThePoleCollidesInEveryRun) {
  const Robot& robot = Pole();
  const CollisionChecker checker(robot);
  ASSERT_FALSE(checker.InCollision(HomeWithS0(0.25)));
  ASSERT_FALSE(checker.InCollision(HomeWithS0(0.95)));
  ASSERT_TRUE(checker.InCollision(HomeWithS0(0.6)));
  const Trajectory nominal = ThroughPole();
  const NoiseModel noise = NoiseModel::Default(robot.dof());
  ExecutionSettings settings;
  settings.runs = 8;
  settings.seed = 11;
  const ExecutionResult e = Execute(robot, nominal, noise, HandLqg(nominal, noise), settings);
  EXPECT_EQ(e.continuous_collisions(), 8);
  EXPECT_EQ(e.discrete_collisions(), 8);
  EXPECT_FALSE(Evaluate(e, 0.1).satisfies_continuous);
  EXPECT_FALSE(Evaluate(e, 0.1).satisfies_discrete);
  // independent check of the discrete record: c(q) at the true waypoint positions
  for (const ExecutionRun& r : e.runs) {
    ASSERT_EQ(r.first_collision_geoms.size(), 2u);
    EXPECT_EQ(r.first_collision_geoms[1], "pole");
    EXPECT_GT(r.first_collision_time, 0);
    ASSERT_EQ(r.waypoint_deviation.size(), 15u);
    std::vector<int> colliding;
    for (int t = 0; t < 15; ++t) {
      const Eigen::VectorXd q = nominal.q[t] + r.waypoint_deviation[t].head(7);
      if (checker.InCollision(q)) colliding.push_back(t);
    }
    EXPECT_EQ(r.colliding_waypoints, colliding);
    EXPECT_EQ(r.first_collision_waypoint, colliding.front());
    // the first contact is no later than the first colliding waypoint
    EXPECT_LE(r.first_collision_time, r.first_collision_waypoint * nominal.dt + 1e-12);
    EXPECT_NEAR(r.end_time, nominal.duration(), 1e-12);
  }
}

TEST(Executor, StopAtFirstCollisionEndsTheRun) {
  const Robot& robot = Pole();
  const Trajectory nominal = ThroughPole();
  const NoiseModel noise = NoiseModel::Default(robot.dof());
  const LqgResult lqg = HandLqg(nominal, noise);
  ExecutionSettings settings;
  settings.runs = 3;
  const ExecutionResult full = Execute(robot, nominal, noise, lqg, settings);
  settings.stop_at_first_collision = true;
  const ExecutionResult stopped = Execute(robot, nominal, noise, lqg, settings);
  for (int i = 0; i < 3; ++i) {
    const ExecutionRun& a = full.runs[i];
    const ExecutionRun& b = stopped.runs[i];
    EXPECT_EQ(b.first_collision_time, a.first_collision_time);
    EXPECT_EQ(b.first_collision_geoms, a.first_collision_geoms);
    EXPECT_EQ(b.end_time, b.first_collision_time);
    EXPECT_LT(b.waypoint_deviation.size(), a.waypoint_deviation.size());
    const size_t k = b.waypoint_deviation.size();
    EXPECT_EQ(b.waypoint_deviation.back(), a.waypoint_deviation[k - 1]);
  }
}

// until the first contact, simulating contact forces changes nothing; the arm is then pushed
TEST(Executor, ContactForcesOnlyActAfterTheFirstContact) {
  const Robot& robot = Pole();
  const Trajectory nominal = ThroughPole();
  const NoiseModel noise = NoiseModel::Default(robot.dof());
  const LqgResult lqg = HandLqg(nominal, noise);
  ExecutionSettings settings;
  settings.runs = 2;
  const ExecutionResult off = Execute(robot, nominal, noise, lqg, settings);
  settings.contact_forces = true;
  const ExecutionResult on = Execute(robot, nominal, noise, lqg, settings);
  for (int i = 0; i < 2; ++i) {
    EXPECT_TRUE(on.runs[i].collided);
    EXPECT_EQ(on.runs[i].first_collision_time, off.runs[i].first_collision_time);
    EXPECT_EQ(on.runs[i].first_collision_geoms, off.runs[i].first_collision_geoms);
    const int before = static_cast<int>(off.runs[i].first_collision_time / nominal.dt);
    for (int t = 0; t <= before; ++t) {
      EXPECT_EQ(on.runs[i].waypoint_deviation[t], off.runs[i].waypoint_deviation[t]);
    }
  }
}

TEST(Executor, APlanFarFromObstaclesNeverCollides) {
  const Robot& robot = Pole();
  const CollisionChecker checker(robot);
  const Trajectory nominal = Line(HomeWithS0(-0.4), HomeWithS0(0.0), 12, 0.1);
  for (const auto& q : nominal.q) ASSERT_GT(checker.MinDistance(q, 0.3), 0.07);
  const NoiseModel noise = NoiseModel::Default(robot.dof());
  ExecutionSettings settings;
  settings.runs = 8;
  const ExecutionResult e = Execute(robot, nominal, noise, HandLqg(nominal, noise), settings);
  EXPECT_EQ(e.continuous_collisions(), 0);
  EXPECT_EQ(e.discrete_collisions(), 0);
  EXPECT_TRUE(Evaluate(e, 0.1).satisfies_continuous);
  for (const ExecutionRun& r : e.runs) {
    EXPECT_LT(r.max_position_error, 0.1);
    EXPECT_GT(r.max_position_error, 0);
  }
}

// skipping the steps that a distance bound proves free changes no result; a pass through the
// pole and a near miss (the forearm stopping millimetres short of it), with noise
TEST(Executor, SkippingFreeStepsGivesTheSameRuns) {
  const Robot& robot = Pole();
  const NoiseModel noise = Noise(0.003, 0.003, 2e-3, 0.01, 0.05);
  std::vector<int> collided;  // runs in contact, per trajectory
  // and a graze (the forearm reaches the pole in some runs)
  for (const Trajectory& nominal :
       {ThroughPole(), Line(HomeWithS0(-0.2), HomeWithS0(0.445), 12, 0.1),
        Line(HomeWithS0(0.1), HomeWithS0(0.448), 10, 0.1)}) {
    const LqgResult lqg = HandLqg(nominal, noise);
    ExecutionSettings settings;
    settings.runs = 6;
    settings.seed = 5;
    const ExecutionResult skip = Execute(robot, nominal, noise, lqg, settings);
    settings.skip_free_steps = false;
    const ExecutionResult every = Execute(robot, nominal, noise, lqg, settings);
    for (int i = 0; i < settings.runs; ++i) ExpectSameRun(skip.runs[i], every.runs[i]);
    collided.push_back(skip.continuous_collisions());
  }
  // the cases the comparison is about happened: every run through the pole collides, and the
  // grazes collide in some runs and not in others
  EXPECT_EQ(collided[0], 6);
  EXPECT_GT(collided[1] + collided[2], 0);
  EXPECT_LT(collided[1] + collided[2], 12);
}

// --- reproducibility ------------------------------------------------------------------------

TEST(Executor, SameSeedSameRunsWhateverTheThreadCount) {
  const Robot& robot = Pole();
  const Trajectory nominal = Line(HomeWithS0(0.1), HomeWithS0(0.448), 10, 0.1);
  const NoiseModel noise = Noise(0.01, 0.01, 0.01, 0.01, 0.05, 0.002);
  const LqgResult lqg = HandLqg(nominal, noise);
  ExecutionSettings settings;
  settings.runs = 6;
  settings.seed = 42;
  const ExecutionResult one = Execute(robot, nominal, noise, lqg, settings, nullptr, {1});
  int progress_calls = 0, last_done = 0;
  const auto progress = [&](int done, int total) {
    ++progress_calls;
    EXPECT_EQ(total, 6);
    EXPECT_GT(done, last_done);
    last_done = done;
  };
  const ExecutionResult two = Execute(robot, nominal, noise, lqg, settings, progress, {2});
  EXPECT_GE(progress_calls, 1);
  EXPECT_EQ(last_done, 6);
  const ExecutionResult again = Execute(robot, nominal, noise, lqg, settings, nullptr, {2});
  for (int i = 0; i < 6; ++i) {
    ExpectSameRun(one.runs[i], two.runs[i]);
    ExpectSameRun(one.runs[i], again.runs[i]);
  }
  // this plan grazes the pole in some runs, not all
  EXPECT_GT(one.continuous_collisions(), 0);
  EXPECT_LT(one.continuous_collisions(), 6);
  EXPECT_EQ(one.continuous_collisions(), two.continuous_collisions());
  settings.seed = 43;
  const ExecutionResult other = Execute(robot, nominal, noise, lqg, settings);
  EXPECT_NE(other.runs[0].waypoint_deviation[3], one.runs[0].waypoint_deviation[3]);
}

// --- the kalman filter ----------------------------------------------------------------------

// Wilson-Hilferty quantile of chi-square(k) at standard normal quantile z
double ChiSquareQuantile(double k, double z) {
  const double c = 2 / (9 * k);
  return k * std::pow(1 - c + z * std::sqrt(c), 3);
}

// the estimate error x - xh of the filter running on simulated observations is consistent with
// the filter's covariance P_t: over 200 runs, sum_runs e^T P^-1 e lies within the two-sided
// 99.9% bounds of chi-square(200 x 14) at every waypoint (the full dynamics realize the double
// integrator up to semi-implicit Euler's O(h / dT) terms)
TEST(Executor, KalmanEstimateErrorIsConsistentWithItsCovariance) {
  const Robot& robot = Pole();
  // slow (small qdd, so the h/2 qdd velocity lag is negligible) and far from obstacles
  const Trajectory nominal = Line(HomeWithS0(-0.35), HomeWithS0(-0.05), 13, 0.1);
  const NoiseModel noise = Noise(0.01, 0.02, 0.02, 0.01, 0.05);
  const LqgResult lqg = HandLqg(nominal, noise);
  ExecutionSettings settings;
  settings.runs = 200;
  settings.seed = 2024;
  const ExecutionResult e = Execute(robot, nominal, noise, lqg, settings);
  const int T = nominal.size(), n = 2 * robot.dof();
  const double k = settings.runs * n;
  const double lo = ChiSquareQuantile(k, -3.29), hi = ChiSquareQuantile(k, 3.29);
  double total = 0;
  for (int t = 0; t < T; ++t) {
    const Eigen::LDLT<Eigen::MatrixXd> P(lqg.P[t]);
    double nees = 0;
    for (const ExecutionRun& r : e.runs) {
      const Eigen::VectorXd err = r.waypoint_deviation[t] - r.waypoint_estimate[t];
      nees += err.dot(P.solve(err));
    }
    EXPECT_GT(nees, lo) << "waypoint " << t;
    EXPECT_LT(nees, hi) << "waypoint " << t;
    total += nees / k;
    std::printf("waypoint %2d: NEES / (runs x 14) = %.3f (99.9%% bounds %.3f, %.3f)\n", t, nees / k,
                lo / k, hi / k);
  }
  EXPECT_NEAR(total / T, 1.0, 0.06);
  EXPECT_EQ(e.continuous_collisions(), 0);
}

// --- control steps between waypoints -------------------------------------------------------

TEST(Executor, ControlStepsDivideTheWaypointIntervalAndTrackWithoutNoise) {
  const Robot& robot = Pole();
  const Trajectory nominal = Line(HomeWithS0(-0.3), HomeWithS0(0.1), 11, 0.13);
  LqgSettings three;
  three.control_period = 0.05;  // 0.13 s in 3 steps of 0.0433 s
  const LqgResult lqg = ComputeLqgMp(robot, nominal, NoiseModel::Default(robot.dof()), three);
  ASSERT_EQ(lqg.substeps, 3);
  ExecutionSettings settings;
  settings.runs = 1;
  const Executor executor(robot, nominal, ZeroNoise(), lqg, settings);
  EXPECT_EQ(executor.steps_per_waypoint(), 66);  // 3 x ceil(0.0433 s / 0.002 s)
  EXPECT_NEAR(executor.physics_timestep(), 0.13 / 66, 1e-15);
  const ExecutionResult e = executor.RunBatch();
  const ExecutionRun& r = e.runs.at(0);
  EXPECT_LT(r.max_position_error, 1e-9);
  EXPECT_NEAR(r.end_time, nominal.duration(), 1e-12);
  ASSERT_EQ(r.waypoint_deviation.size(), 11u);
  ASSERT_EQ(r.waypoint_estimate.size(), 11u);
  for (int t = 0; t < 11; ++t) EXPECT_LT(r.waypoint_estimate[t].cwiseAbs().maxCoeff(), 1e-6);
}

// Executions with the filter and controller at every control step: the state deviation at the
// waypoints has LQG-MP's covariance at those steps (NEES within its 99.9% chi-square band), and
// not the larger one of one control step per waypoint interval.
TEST(Executor, StateCovarianceAtWaypointsMatchesLqgMpWithControlSteps) {
  const Robot& robot = Pole();
  const Trajectory nominal = Line(HomeWithS0(-0.35), HomeWithS0(-0.05), 13, 0.1);
  const NoiseModel noise = Noise(0.01, 0.02, 0.02, 0.01, 0.05, 0.02);
  LqgSettings four;
  four.control_period = 0.025;
  const LqgResult lqg = ComputeLqgMp(robot, nominal, noise, four);
  const LqgResult per_waypoint = ComputeLqgMp(robot, nominal, noise);
  ASSERT_EQ(lqg.substeps, 4);
  ExecutionSettings settings;
  settings.runs = 200;
  settings.seed = 77;
  const ExecutionResult e = Execute(robot, nominal, noise, lqg, settings);
  const int T = nominal.size(), n = 2 * robot.dof();
  const double k = settings.runs * n;
  const double lo = ChiSquareQuantile(k, -3.29), hi = ChiSquareQuantile(k, 3.29);
  double total = 0, total_per_waypoint = 0;
  for (int t = 1; t < T; ++t) {
    const Eigen::LDLT<Eigen::MatrixXd> S(lqg.StateCovariance(t));
    const Eigen::LDLT<Eigen::MatrixXd> S1(per_waypoint.StateCovariance(t));
    const Eigen::LDLT<Eigen::MatrixXd> P(lqg.P[t * lqg.substeps]);
    double nees = 0, nees_per_waypoint = 0, nees_filter = 0;
    for (const ExecutionRun& r : e.runs) {
      const Eigen::VectorXd& x = r.waypoint_deviation[t];
      const Eigen::VectorXd err = x - r.waypoint_estimate[t];
      nees += x.dot(S.solve(x));
      nees_per_waypoint += x.dot(S1.solve(x));
      nees_filter += err.dot(P.solve(err));
    }
    EXPECT_GT(nees, lo) << "waypoint " << t;
    EXPECT_LT(nees, hi) << "waypoint " << t;
    EXPECT_GT(nees_filter, lo) << "waypoint " << t;
    EXPECT_LT(nees_filter, hi) << "waypoint " << t;
    total += nees / k;
    total_per_waypoint += nees_per_waypoint / k;
  }
  std::printf(
      "NEES / (runs x 14), mean over waypoints: %.3f against these control steps, %.3f "
      "against one per interval\n",
      total / (T - 1), total_per_waypoint / (T - 1));
  EXPECT_NEAR(total / (T - 1), 1.0, 0.06);
  // the per-waypoint model's covariance is too wide for these executions
  EXPECT_LT(total_per_waypoint / (T - 1), 0.8);
}

// --- bad input ------------------------------------------------------------------------------

TEST(Executor, RejectsBadInput) {
  const Robot& robot = Pole();
  const Trajectory nominal = Line(HomeWithS0(-0.3), HomeWithS0(0.0), 5, 0.1);
  const NoiseModel noise = NoiseModel::Default(robot.dof());
  const LqgResult lqg = HandLqg(nominal, noise);
  auto expect_error = [&](const Trajectory& tr, const NoiseModel& nz, const LqgResult& l,
                          const ExecutionSettings& s, const std::string& needle) {
    try {
      Executor(robot, tr, nz, l, s);
      ADD_FAILURE() << "no error for " << needle;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  ExecutionSettings zero_runs;
  zero_runs.runs = 0;
  expect_error(nominal, noise, lqg, zero_runs, "runs = 0");
  NoiseModel short_noise = noise;
  short_noise.acceleration_psd.resize(3);
  expect_error(nominal, short_noise, lqg, {}, "acceleration_psd");
  NoiseModel negative = noise;
  negative.initial_position_std[2] = -1;
  expect_error(nominal, negative, lqg, {}, "initial_position_std[2]");
  LqgResult fewer = lqg;
  fewer.L.pop_back();
  expect_error(nominal, noise, fewer, {}, "LQR gains");
  LqgResult other_dt = lqg;
  other_dt.dt = 0.2;
  expect_error(nominal, noise, other_dt, {}, "dt");
  LqgResult bad_k = lqg;
  bad_k.K[2] = Eigen::MatrixXd::Zero(14, 5);
  expect_error(nominal, noise, bad_k, {}, "K[2]");
  LqgResult other_substeps = lqg;
  other_substeps.substeps = 2;  // gains for one control step per interval
  expect_error(nominal, noise, other_substeps, {}, "2 control steps per interval");
  LqgResult no_substeps = lqg;
  no_substeps.substeps = 0;
  expect_error(nominal, noise, no_substeps, {}, "0 control steps per waypoint interval");
  Trajectory single = nominal;
  single.q.resize(1);
  single.qd.resize(1);
  single.qdd.resize(1);
  expect_error(single, noise, lqg, {}, "waypoints");

  // an arm without motors
  const test::TempFile xml(test::ProbeArmXml("type=\"sphere\" size=\"0.02\"", ""));
  const Robot probe = Robot::Load(xml.path());
  Trajectory probe_line = TimeParameterize(
      Resample({Eigen::VectorXd::Zero(7), Eigen::VectorXd::Constant(7, 0.1)}, 4), 0.1);
  const NoiseModel probe_noise = NoiseModel::Default(7);
  try {
    Executor(probe, probe_line, probe_noise, HandLqg(probe, probe_line, probe_noise), {});
    ADD_FAILURE() << "no error for a model without motors";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("right_s0 has 0 joint motors"), std::string::npos)
        << e.what();
  }
}

// --- uncertain obstacles --------------------------------------------------------------------

const Robot& UncertainPole() {
  static const Robot robot = Robot::Load(SourcePath("scenes/tabletop_pole_uncertain.xml"));
  return robot;
}

// s0 at which the arm at HomeWithS0(s0) is `clearance` (m) from the nominal pole
double S0AtClearance(double clearance) {
  const CollisionChecker checker(Pole());
  double free = 0.25, hit = 0.6;
  for (int i = 0; i < 40; ++i) {
    const double mid = 0.5 * (free + hit);
    (checker.MinDistance(HomeWithS0(mid), 0.1) > clearance ? free : hit) = mid;
  }
  return free;
}

// without arm noise, a motion that ends 5 mm from the nominal pole never collides in the nominal
// scene, and collides in a run of the uncertain one exactly when the checker, with the pole at
// the run's draw, finds the end in collision
TEST(Executor, EachRunKeepsOneDrawOfTheUncertainObstacles) {
  const Robot& robot = UncertainPole();
  ASSERT_EQ(robot.uncertain_obstacles().size(), 1u);
  // slow enough for the motors: without noise the arm follows the nominal exactly
  const Trajectory nominal = Line(HomeWithS0(0.1), HomeWithS0(S0AtClearance(0.005)), 11, 0.2);
  const LqgResult lqg = HandLqg(nominal, Noise(0.005, 0.005, 1e-3, 0.01, 0.05));
  ExecutionSettings settings;
  settings.runs = 24;
  settings.seed = 3;
  const ExecutionResult fixed = Execute(Pole(), nominal, ZeroNoise(), lqg, settings);
  EXPECT_EQ(fixed.continuous_collisions(), 0);
  EXPECT_TRUE(fixed.runs[0].obstacle_draw.empty());
  const ExecutionResult one = Execute(robot, nominal, ZeroNoise(), lqg, settings, nullptr, {1});
  const ExecutionResult two = Execute(robot, nominal, ZeroNoise(), lqg, settings, nullptr, {2});
  const CollisionChecker checker(robot);
  DataPtr d = robot.MakeData();
  for (int i = 0; i < settings.runs; ++i) {
    const ExecutionRun& r = one.runs[i];
    ExpectSameRun(r, two.runs[i]);
    EXPECT_EQ(r.obstacle_draw, two.runs[i].obstacle_draw);
    ASSERT_EQ(r.obstacle_draw.size(), 4u);
    ASSERT_LT(r.max_position_error, 1e-9);
    EXPECT_EQ(r.obstacle_draw[2], 0);  // the declared z std is 0
    EXPECT_EQ(r.obstacle_draw[3], 0);  // no yaw declared
    const ObstacleShift shift = checker.ObstacleShiftOf(
        {Eigen::Vector3d(r.obstacle_draw[0], r.obstacle_draw[1], 0)}, {0.0});
    EXPECT_EQ(r.collided, checker.InCollision(d.get(), nominal.q.back(), shift)) << "run " << i;
    // the draws differ between runs
    if (i > 0) {
      EXPECT_NE(r.obstacle_draw[0], one.runs[i - 1].obstacle_draw[0]);
    }
  }
  EXPECT_GT(one.continuous_collisions(), 0);
  EXPECT_LT(one.continuous_collisions(), settings.runs);
}

// the obstacle draw has a stream of its own: with arm noise, the arm's runs are the same in the
// nominal and the uncertain scene
TEST(Executor, UncertainObstaclesLeaveTheArmsNoiseAsItWas) {
  const Trajectory nominal = Line(HomeWithS0(-0.3), HomeWithS0(0.1), 6, 0.1);
  const NoiseModel noise = Noise(0.01, 0.01, 0.01, 0.01, 0.05, 0.002);
  const LqgResult lqg = HandLqg(nominal, noise);
  ExecutionSettings settings;
  settings.runs = 3;
  const ExecutionResult a = Execute(Pole(), nominal, noise, lqg, settings);
  const ExecutionResult b = Execute(UncertainPole(), nominal, noise, lqg, settings);
  for (int i = 0; i < settings.runs; ++i) ExpectSameRun(a.runs[i], b.runs[i]);
}

}  // namespace
}  // namespace pchekov
