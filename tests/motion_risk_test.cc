// The whole motion's collision probability (EstimateMotionRisk) on the probe arm beside a block,
// against the segment estimate, an independent brute-force Monte Carlo and its own intervals.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <string>

#include "pchekov/error.h"
#include "pchekov/lqg.h"
#include "pchekov/risk.h"
#include "test_util.h"

namespace pchekov {
namespace {

using test::ProbeArmXml;
using test::TempFile;

Eigen::MatrixXd SquareRoot(const Eigen::MatrixXd& C) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(C);
  return eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
}

// a straight rest-to-rest motion of `count` waypoints dt apart
Trajectory Line(const Eigen::VectorXd& q0, const Eigen::VectorXd& q1, int count, double dt) {
  Path path;
  for (int k = 0; k < count; ++k) path.push_back(q0 + (q1 - q0) * k / (count - 1.0));
  return TimeParameterize(path, dt);
}

// the probe arm of risk_test.cc's RiskProbeTest beside its block, and motions along and away
// from the block's face
class MotionRiskTest : public ::testing::Test {
 protected:
  MotionRiskTest()
      : file_(ProbeArmXml(
            R"(type="sphere" size="0.05" pos="0.05 0 0")",
            R"(<geom name="block" type="box" pos="0.45 0.18 0.1" size="0.1 0.1 0.1"/>)")),
        robot_(Robot::Load(file_.path())),
        checker_(robot_) {
    mean_ = Eigen::VectorXd::Zero(7);
    mean_ << 0.02, 0.1, -0.2, -0.1, 0.3, 0.05, 0.1;
    noise_ = NoiseModel::Default(7);
    noise_.initial_position_std.setConstant(0.03);
    noise_.initial_velocity_std.setConstant(0.02);
    noise_.acceleration_psd.setConstant(0.02);
  }

  // along the block's face: s1 lifts the probe by 0.18 m past it
  Trajectory AlongBlock(int count) const {
    Eigen::VectorXd q0 = mean_, q1 = mean_;
    q0[1] -= 0.1;
    q1[1] += 0.1;
    return Line(q0, q1, count, 0.25);
  }

  LqgResult Lqg(const Trajectory& trajectory, double control_period = 0) const {
    LqgSettings settings;
    settings.control_period = control_period;
    return ComputeLqgMp(robot_, trajectory, noise_, settings);
  }

  TempFile file_;
  Robot robot_;
  CollisionChecker checker_;
  Eigen::VectorXd mean_;
  NoiseModel noise_;
};

MotionRiskSettings Mc(int samples, std::uint64_t seed) {
  MotionRiskSettings s;
  s.estimator = RiskEstimator::kMonteCarlo;
  s.samples = samples;
  s.seed = seed;
  return s;
}

// the brute force: the linear closed loop simulated here (true deviation, noisy observations,
// Kalman filter, LQR), the true state nominal + DeviationAt checked by c(q) every `step` seconds
double BruteForceRisk(const CollisionChecker& checker, const Trajectory& trajectory,
                      const LqgResult& lqg, int samples, double step, std::uint64_t seed) {
  const int n = 14, m = static_cast<int>(lqg.N.rows()), J = lqg.control_steps();
  const Eigen::MatrixXd sqrt_m = SquareRoot(lqg.M), sqrt_n = SquareRoot(lqg.N);
  const Eigen::MatrixXd sqrt_p0 = SquareRoot(lqg.P[0]);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  auto standard = [&](int size) {
    Eigen::VectorXd v(size);
    for (int i = 0; i < size; ++i) v[i] = normal(rng);
    return v;
  };
  DataPtr d = checker.robot().MakeData();
  int hits = 0;
  for (int s = 0; s < samples; ++s) {
    Eigen::MatrixXd y(2 * n, J);
    Eigen::VectorXd x = sqrt_p0 * standard(n), xh = Eigen::VectorXd::Zero(n);
    for (int t = 0; t < J; ++t) {
      if (t > 0) {
        const Eigen::VectorXd u = lqg.L[t - 1] * xh;
        x = lqg.A * x + lqg.B * u + sqrt_m * standard(n);
        const Eigen::VectorXd z = lqg.H[t] * x + sqrt_n * standard(m);
        const Eigen::VectorXd prior = lqg.A * xh + lqg.B * u;
        xh = prior + lqg.K[t] * (z - lqg.H[t] * prior);
      }
      y.col(t) << x, xh;
    }
    for (double time = 0; time <= trajectory.duration() + 1e-12; time += step) {
      const Eigen::VectorXd q = Sample(trajectory, time).q + lqg.DeviationAt(y, time).head(7);
      if (checker.InCollision(d.get(), q)) {
        ++hits;
        break;
      }
    }
  }
  return static_cast<double>(hits) / samples;
}

TEST_F(MotionRiskTest, FarFromObstaclesIsZeroWithASmallInterval) {
  Eigen::VectorXd q0 = mean_, q1 = mean_;
  q0[0] = q1[0] = -1.5;  // the arm turned away from the block
  q1[1] += 0.3;
  const Trajectory trajectory = Line(q0, q1, 6, 0.25);
  for (int t = 0; t < trajectory.size(); ++t) {
    ASSERT_GT(checker_.MinDistance(trajectory.q[t], 0.3), 0.2) << t;
  }
  const LqgResult lqg = Lqg(trajectory);
  for (auto estimator : {RiskEstimator::kMonteCarlo, RiskEstimator::kQuasiMonteCarlo}) {
    MotionRiskSettings s;
    s.estimator = estimator;
    const MotionRisk r = EstimateMotionRisk(checker_, trajectory, lqg, s);
    EXPECT_EQ(r.estimate, 0);
    EXPECT_EQ(r.collisions, 0);
    EXPECT_EQ(r.samples, 1024);
    EXPECT_EQ(r.lower, 0);
    // clopper-pearson of 0 in 1024 at 95%: 1 - 0.025^(1/1024)
    EXPECT_NEAR(r.upper, 1 - std::pow(0.025, 1.0 / 1024), 1e-9);
    EXPECT_GT(r.distance_queries, 0);
  }
}

// the whole motion collides at least as often as its riskiest waypoint and at most as often as
// the union bound over its segments, within 3.5 standard errors of the estimates
TEST_F(MotionRiskTest, BetweenLargestWaypointAndSumOfSegments) {
  const Trajectory trajectory = AlongBlock(5);
  const LqgResult lqg = Lqg(trajectory);
  RiskSettings segment;
  segment.estimator = RiskEstimator::kMonteCarlo;
  segment.samples = 4000;
  const TrajectoryRisk risk =
      EstimateTrajectoryRisk(checker_, trajectory, lqg.PositionCovariances(), segment);
  const MotionRisk whole = EstimateMotionRisk(checker_, trajectory, lqg, Mc(4000, 3));
  const double largest = *std::max_element(risk.waypoint.begin(), risk.waypoint.end());
  std::printf("whole %.4f [%.4f, %.4f]; largest waypoint %.4f; segments sum %.4f\n", whole.estimate,
              whole.lower, whole.upper, largest, risk.total);
  ASSERT_GT(largest, 0.02);  // the test means something
  ASSERT_LT(whole.estimate, 0.9);
  auto se = [](double p, int n) { return std::sqrt(std::max(p * (1 - p), 1e-4) / n); };
  EXPECT_GE(whole.estimate,
            largest - 3.5 * std::hypot(se(largest, 4000), se(whole.estimate, 4000)));
  double segments_se = 0;
  for (double r : risk.segment) segments_se += se(r, 4000);  // correlated: add them
  EXPECT_LE(whole.estimate, risk.total + 3.5 * (segments_se + se(whole.estimate, 4000)));
  // and the continuous check matters: the motion collides more often than any waypoint
  EXPECT_GT(whole.estimate, largest);
}

// against the brute force, with and without control substeps
TEST_F(MotionRiskTest, MatchesBruteForceMonteCarloOfTheClosedLoop) {
  const Trajectory trajectory = AlongBlock(3);
  for (double period : {0.0, 0.1}) {
    const LqgResult lqg = Lqg(trajectory, period);
    const int brute_samples = 6000, samples = 12000;
    const double brute = BruteForceRisk(checker_, trajectory, lqg, brute_samples, 0.002, 11);
    for (auto estimator : {RiskEstimator::kMonteCarlo, RiskEstimator::kQuasiMonteCarlo}) {
      MotionRiskSettings s = Mc(samples, 5);
      s.estimator = estimator;
      s.replicates = 20;
      const MotionRisk r = EstimateMotionRisk(checker_, trajectory, lqg, s);
      std::printf("period %g %s: %.4f [%.4f, %.4f], brute force %.4f\n", period,
                  ToString(estimator).c_str(), r.estimate, r.lower, r.upper, brute);
      ASSERT_GT(brute, 0.05);
      ASSERT_LT(brute, 0.95);
      // 3.5 standard errors of the difference of two independent estimates
      const double tolerance =
          3.5 * std::sqrt(brute * (1 - brute) * (1.0 / brute_samples + 1.0 / samples));
      EXPECT_NEAR(r.estimate, brute, tolerance)
          << "period " << period << " " << ToString(estimator);
    }
  }
}

TEST_F(MotionRiskTest, SameResultOnOneAndTwoThreads) {
  const Trajectory trajectory = AlongBlock(4);
  const LqgResult lqg = Lqg(trajectory, 0.1);
  for (auto estimator : {RiskEstimator::kMonteCarlo, RiskEstimator::kQuasiMonteCarlo}) {
    for (bool shortcut : {true, false}) {
      MotionRiskSettings s = Mc(256, 9);
      s.estimator = estimator;
      s.shortcut = shortcut;
      const MotionRisk a = EstimateMotionRisk(checker_, trajectory, lqg, s, Context(1));
      const MotionRisk b = EstimateMotionRisk(checker_, trajectory, lqg, s, Context(2));
      EXPECT_GT(a.collisions, 0);
      EXPECT_EQ(a.estimate, b.estimate);
      EXPECT_EQ(a.lower, b.lower);
      EXPECT_EQ(a.upper, b.upper);
      EXPECT_EQ(a.collisions, b.collisions);
      EXPECT_EQ(a.collision_checks, b.collision_checks);
      EXPECT_EQ(a.distance_queries, b.distance_queries);
    }
  }
}

// 95% intervals of independent small estimates cover a large reference's value: at least 33 of
// 40 (a 95% interval misses 8 or more of 40 with probability ~0.001)
TEST_F(MotionRiskTest, IntervalsCoverTheRisk) {
  const Trajectory trajectory = AlongBlock(3);
  const LqgResult lqg = Lqg(trajectory);
  const MotionRisk reference = EstimateMotionRisk(checker_, trajectory, lqg, Mc(10000, 1000));
  ASSERT_GT(reference.estimate, 0.05);
  for (auto estimator : {RiskEstimator::kMonteCarlo, RiskEstimator::kQuasiMonteCarlo}) {
    int covered = 0;
    for (int k = 0; k < 40; ++k) {
      MotionRiskSettings s = Mc(160, 2000 + k);
      s.estimator = estimator;
      s.replicates = 10;
      const MotionRisk r = EstimateMotionRisk(checker_, trajectory, lqg, s);
      covered += r.lower <= reference.estimate && reference.estimate <= r.upper;
    }
    std::printf("%s: %d of 40 intervals cover %.4f\n", ToString(estimator).c_str(), covered,
                reference.estimate);
    EXPECT_GE(covered, 33) << ToString(estimator);
  }
}

void ExpectError(const std::function<void()>& call, const std::string& part) {
  try {
    call();
    ADD_FAILURE() << "no error; expected one naming " << part;
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(part), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    EXPECT_EQ(what.rfind("EstimateMotionRisk: ", 0), 0u) << what;
  }
}

TEST_F(MotionRiskTest, BadInputNamesTheField) {
  const Trajectory trajectory = AlongBlock(3);
  const LqgResult lqg = Lqg(trajectory);
  auto run = [&](const MotionRiskSettings& s) {
    return [&, s] { EstimateMotionRisk(checker_, trajectory, lqg, s); };
  };
  MotionRiskSettings s;
  s.samples = 5;  // 0 of 5 cannot bound a 95% interval below 1/2
  ExpectError(run(s), "settings.samples = 5");
  s = {};
  s.confidence = 1.0;
  ExpectError(run(s), "settings.confidence");
  s.confidence = 0;
  ExpectError(run(s), "settings.confidence");
  s = {};
  s.replicates = 7;  // does not divide 1024
  ExpectError(run(s), "settings.replicates = 7");
  s.replicates = 1;
  ExpectError(run(s), "settings.replicates = 1");
  s = {};
  s.estimator = RiskEstimator::kGaussHermite;
  ExpectError(run(s), "settings.estimator");
  s = {};
  s.edge_resolution = 0;
  ExpectError(run(s), "settings.edge_resolution");
  const LqgResult other = Lqg(AlongBlock(4));
  ExpectError([&] { EstimateMotionRisk(checker_, trajectory, other, {}); }, "LQG-MP result");
  ExpectError([&] { EstimateMotionRisk(checker_, trajectory, lqg, {}, Context(-1)); },
              "context.threads");
  // a cancelled context stops the estimate
  Cancellation cancel;
  cancel.Request();
  EXPECT_THROW(
      EstimateMotionRisk(checker_, trajectory, lqg, {}, Context(1, Termination().Or(cancel))),
      Stopped);
}

}  // namespace
}  // namespace pchekov
