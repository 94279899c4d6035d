#include "pchekov/risk.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <random>
#include <string>

#include "pchekov/error.h"
#include "pchekov/quadrature.h"
#include "random_covariance.h"
#include "test_util.h"

namespace pchekov {
namespace {

using test::ArmXmlOpening;
using test::ProbeArmXml;
using test::TempFile;

// 7 coaxial hinges about the world z axis, so the probe sphere (radius 0.05 m, 0.5 m from the
// axis) turns by phi = sum of the joint angles. A box fills y >= 0.25: the probe touches it when
// 0.5 sin(phi) + 0.05 > 0.25, i.e. phi > asin(0.4), a half-space in joint space.
std::string CoaxialArmXml() {
  const char* joints[] = {"s0", "s1", "e0", "e1", "w0", "w1", "w2"};
  std::string xml = ArmXmlOpening() + R"(    <geom name="wall" type="box" pos="0.5 0.75 0" size="0.5 0.5 0.5"/>
)";
  std::string close;
  for (const char* j : joints) {
    xml += std::string("<body name=\"b_") + j + "\"><inertial pos=\"0 0 0\" mass=\"1\" " +
           "diaginertia=\"0.01 0.01 0.01\"/><joint name=\"right_" + j +
           "\" axis=\"0 0 1\" range=\"-3 3\"/>\n";
    close += "</body>";
  }
  xml += R"(<geom name="probe" class="arm" type="sphere" size="0.05" pos="0.5 0 0"/>
<site name="right_gripper" pos="0.5 0 0"/>)" +
         close + R"(
  </worldbody>
  <keyframe><key name="home" qpos="0 0 0 0 0 0 0"/></keyframe>
</mujoco>
)";
  return xml;
}

const double kPhiStar = std::asin(0.4);

// a random correlated covariance A A^T (dof x dof) of rank `rank`, scaled so that the sum of
// the joint angles has standard deviation `sigma_sum`
Eigen::MatrixXd RandomCovariance(int dof, int rank, double sigma_sum, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd a(dof, rank);
  for (int i = 0; i < dof; ++i) {
    for (int k = 0; k < rank; ++k) a(i, k) = normal(rng);
  }
  Eigen::MatrixXd s = a * a.transpose();
  const double sum_var = Eigen::VectorXd::Ones(dof).dot(s * Eigen::VectorXd::Ones(dof));
  return s * (sigma_sum * sigma_sum / sum_var);
}

// independent plain monte carlo: llt of the (full-rank) covariance and std::normal_distribution
struct Reference {
  double p = 0, stderr_ = 0;
};
Reference MonteCarloReference(const CollisionChecker& checker, const Eigen::VectorXd& mean,
                              const Eigen::MatrixXd& covariance, int samples, unsigned seed) {
  const Eigen::MatrixXd l = covariance.llt().matrixL();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  DataPtr d = checker.robot().MakeData();
  Eigen::VectorXd y(mean.size());
  long hits = 0;
  for (int s = 0; s < samples; ++s) {
    for (int i = 0; i < y.size(); ++i) y[i] = normal(rng);
    hits += checker.InCollision(d.get(), mean + l * y);
  }
  Reference r;
  r.p = static_cast<double>(hits) / samples;
  r.stderr_ = std::sqrt(r.p * (1 - r.p) / samples);
  return r;
}

class RiskCoaxialTest : public ::testing::Test {
 protected:
  RiskCoaxialTest()
      : file_(CoaxialArmXml()), robot_(Robot::Load(file_.path())), checker_(robot_) {}
  TempFile file_;
  Robot robot_;
  CollisionChecker checker_;
};

TEST_F(RiskCoaxialTest, HalfSpaceMatchesGaussianCdf) {
  Eigen::VectorXd mean(7);
  mean << 0.05, -0.02, 0.04, 0.03, 0.02, 0.05, 0.03;  // phi = 0.2 rad
  const double sigma = 0.17;
  const Eigen::MatrixXd covariance = RandomCovariance(7, 7, sigma, 3);
  const double exact = NormalCdf((mean.sum() - kPhiStar) / sigma);
  ASSERT_NEAR(exact, 0.1067, 1e-3);

  RiskSettings s;
  for (auto estimator : {RiskEstimator::kMonteCarlo, RiskEstimator::kQuasiMonteCarlo}) {
    s.estimator = estimator;
    for (int samples : {0, 20000}) {
      s.samples = samples;
      const int n = samples ? samples : 2187;
      const double p = WaypointRisk(checker_, mean, covariance, s);
      EXPECT_NEAR(p, exact, 2.576 * std::sqrt(exact * (1 - exact) / n))
          << ToString(estimator) << " with " << n << " samples";
      if (estimator == RiskEstimator::kQuasiMonteCarlo && samples) {
        // quasi-random points do much better than the plain monte carlo interval
        EXPECT_NEAR(p, exact, 2e-3);
      }
    }
  }

  // gauss-hermite on the full-rank covariance: a coarse but unbiased-looking estimate
  s.estimator = RiskEstimator::kGaussHermite;
  s.samples = 0;
  for (int n : {3, 4, 5}) {
    s.nodes = n;
    EXPECT_NEAR(WaypointRisk(checker_, mean, covariance, s), exact, 0.03) << "nodes " << n;
  }
}

TEST_F(RiskCoaxialTest, GaussHermiteConvergesOnALowRankCovariance) {
  // rank 2: the grid spans only the two directions with variance, so 20 nodes are affordable
  Eigen::VectorXd mean = Eigen::VectorXd::Constant(7, 0.2 / 7);
  const double sigma = 0.15;
  const Eigen::MatrixXd covariance = RandomCovariance(7, 2, sigma, 8);
  const double exact = NormalCdf((mean.sum() - kPhiStar) / sigma);
  RiskSettings s;
  s.estimator = RiskEstimator::kGaussHermite;
  std::vector<double> error;
  for (int n = 1; n <= 20; ++n) {
    s.nodes = n;
    error.push_back(std::abs(WaypointRisk(checker_, mean, covariance, s) - exact));
  }
  // an indicator is not smooth, so the error shrinks slowly and not monotonically (here
  // 0.087 at n = 3, 0.0018 at n = 20)
  EXPECT_GT(error[2], 0.05);   // n = 3
  EXPECT_LT(error[19], 0.01);  // n = 20
  double early = 0, late = 0;
  for (int n = 1; n <= 5; ++n) early += error[n - 1] / 5;
  for (int n = 16; n <= 20; ++n) late += error[n - 1] / 5;
  EXPECT_LT(late, 0.5 * early);
}

TEST_F(RiskCoaxialTest, RankOneCovarianceIsAOneDimensionalRule) {
  // variance on joint e0 only: the estimate is sum_i w_i c(mean + sigma x_i e_e0)
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(7);
  mean[0] = 0.3;
  const double sigma = 0.08;
  Eigen::MatrixXd covariance = Eigen::MatrixXd::Zero(7, 7);
  covariance(2, 2) = sigma * sigma;
  RiskSettings s;
  s.estimator = RiskEstimator::kGaussHermite;
  for (int n : {2, 3, 7, 12, 20}) {
    s.nodes = n;
    const GaussHermiteRule rule = GaussHermite(n);
    double expected = 0;
    for (int i = 0; i < n; ++i) {
      expected += (mean.sum() + sigma * rule.nodes[i] > kPhiStar) ? rule.weights[i] : 0;
    }
    EXPECT_DOUBLE_EQ(WaypointRisk(checker_, mean, covariance, s), expected) << "nodes " << n;
  }
  // zero covariance: the indicator at the mean
  const Eigen::MatrixXd zero = Eigen::MatrixXd::Zero(7, 7);
  EXPECT_EQ(WaypointRisk(checker_, mean, zero, s), 0);
  mean[1] = 0.2;
  EXPECT_EQ(WaypointRisk(checker_, mean, zero, s), 1);
}

// the probe arm with a sphere probe 0.03 m from a box on its +y side
class RiskProbeTest : public ::testing::Test {
 protected:
  RiskProbeTest()
      : file_(ProbeArmXml(R"(type="sphere" size="0.05" pos="0.05 0 0")",
                          R"(<geom name="block" type="box" pos="0.45 0.18 0.1" size="0.1 0.1 0.1"/>)")),
        robot_(Robot::Load(file_.path())),
        checker_(robot_) {
    mean_ = Eigen::VectorXd::Zero(7);
    mean_ << 0.02, 0.1, -0.2, -0.1, 0.3, 0.05, 0.1;
  }

  Eigen::MatrixXd Covariance(double scale, unsigned seed) const {
    return test::RandomCovariance(scale, seed);
  }

  TempFile file_;
  Robot robot_;
  CollisionChecker checker_;
  Eigen::VectorXd mean_;
};

TEST_F(RiskProbeTest, MonteCarloAndQuasiMonteCarloMatchALargeReference) {
  ASSERT_GT(checker_.MinDistance(mean_, 0.1), 0.01);
  const Eigen::MatrixXd covariance = Covariance(0.05, 1);
  const Reference ref = MonteCarloReference(checker_, mean_, covariance, 100000, 7);
  ASSERT_GT(ref.p, 0.02);
  ASSERT_LT(ref.p, 0.4);
  RiskSettings s;
  s.samples = 0;  // as many as the Gauss-Hermite grid: 3^7
  for (auto estimator : {RiskEstimator::kMonteCarlo, RiskEstimator::kQuasiMonteCarlo}) {
    s.estimator = estimator;
    const double p = WaypointRisk(checker_, mean_, covariance, s);
    // 99% interval of the difference of two independent estimates (2187 and 1e5 samples)
    const double tolerance = 2.576 * std::sqrt(ref.p * (1 - ref.p) * (1.0 / 2187 + 1e-5));
    EXPECT_NEAR(p, ref.p, tolerance) << ToString(estimator);
  }
  // gauss-hermite with 3^7 nodes: a tensor grid of 3 nodes per axis integrates the 0/1
  // indicator coarsely (here 0.19 against 0.26), so it is held to within 35% of the reference
  s.estimator = RiskEstimator::kGaussHermite;
  const double gh = WaypointRisk(checker_, mean_, covariance, s);
  EXPECT_NEAR(gh, ref.p, 0.35 * ref.p);
}

TEST(SamplePoints, SamplesOrAsManyAsTheGaussHermiteGrid) {
  RiskSettings s;
  EXPECT_EQ(s.estimator, RiskEstimator::kQuasiMonteCarlo);  // the default, as p-Chekov's
  EXPECT_EQ(SamplePoints(s, 7), 512);
  s.samples = 0;
  EXPECT_EQ(SamplePoints(s, 7), 2187);  // samples 0: 3^7
  s.nodes = 2;
  EXPECT_EQ(SamplePoints(s, 3), 8);
  s.samples = 512;
  EXPECT_EQ(SamplePoints(s, 7), 512);
  s.estimator = RiskEstimator::kGaussHermite;  // the grid, whatever samples says
  EXPECT_EQ(SamplePoints(s, 7), 128);
}

// every field but the timing
void ExpectSameRisk(const TrajectoryRisk& a, const TrajectoryRisk& b, const std::string& what) {
  EXPECT_EQ(a.waypoint, b.waypoint) << what;
  EXPECT_EQ(a.segment, b.segment) << what;
  EXPECT_EQ(a.total, b.total) << what;
}

Trajectory Line(const Eigen::VectorXd& q0, const Eigen::VectorXd& q1, int count, double dt) {
  Path path;
  for (int k = 0; k < count; ++k) path.push_back(q0 + (q1 - q0) * k / (count - 1.0));
  return TimeParameterize(path, dt);
}

TEST_F(RiskProbeTest, ShortcutChangesNoEstimate) {
  RiskSettings on, off;
  off.shortcut = false;
  long skipped = 0, checks_off = 0;
  // waypoints at several scales and covariances, from nearly free to nearly certain collision
  const double scales[] = {0.002, 0.004, 0.008, 0.015, 0.03, 0.06};
  for (unsigned seed = 0; seed < 12; ++seed) {
    const double scale = scales[seed % 6];
    const Eigen::MatrixXd covariance = Covariance(scale, seed);
    for (auto estimator : {RiskEstimator::kGaussHermite, RiskEstimator::kQuasiMonteCarlo}) {
      on.estimator = off.estimator = estimator;
      on.mode = off.mode = RiskMode::kDiscrete;
      on.nodes = off.nodes = 3;
      Trajectory one;
      one.q = {mean_};
      const TrajectoryRisk a = EstimateTrajectoryRisk(checker_, one, {covariance}, on);
      const TrajectoryRisk b = EstimateTrajectoryRisk(checker_, one, {covariance}, off);
      ExpectSameRisk(a, b, "seed " + std::to_string(seed) + " " + ToString(estimator));
      skipped += a.skipped_checks;
      checks_off += b.collision_checks;
      EXPECT_EQ(b.skipped_checks, 0);
      EXPECT_EQ(a.collision_checks + a.skipped_checks, b.collision_checks);
      // one waypoint, no segment: its mean is the only clearance centre and the only query
      EXPECT_EQ(a.center_queries, 1);
      EXPECT_EQ(a.distance_queries, 1);
      EXPECT_EQ(b.distance_queries, 0);
    }
  }
  EXPECT_GT(skipped, 0.2 * checks_off);  // the shortcut is exercised

  // segments: a curved trajectory past the block, continuous mode, both estimator kinds
  Path path = {mean_ + Eigen::VectorXd::Constant(7, -0.1), mean_,
               mean_ + Eigen::VectorXd::Constant(7, 0.05)};
  path[1][0] -= 0.05;
  const Trajectory trajectory = TimeParameterize(path, 0.5);
  std::vector<Eigen::MatrixXd> covariances = {Covariance(0.02, 1), Covariance(0.03, 2),
                                              Covariance(0.025, 3)};
  for (auto estimator : {RiskEstimator::kGaussHermite, RiskEstimator::kMonteCarlo}) {
    on.estimator = off.estimator = estimator;
    on.mode = off.mode = RiskMode::kContinuous;
    on.nodes = off.nodes = 2;
    const TrajectoryRisk a = EstimateTrajectoryRisk(checker_, trajectory, covariances, on);
    const TrajectoryRisk b = EstimateTrajectoryRisk(checker_, trajectory, covariances, off);
    ExpectSameRisk(a, b, "segments " + ToString(estimator));
    EXPECT_GT(a.skipped_checks, 0);
    EXPECT_LT(a.collision_checks, b.collision_checks);
    // every waypoint mean is a centre, node states near the block query too
    EXPECT_GE(a.center_queries, 3);
    EXPECT_LT(a.center_queries, a.distance_queries);
    EXPECT_EQ(b.distance_queries, 0);
    ASSERT_EQ(a.segment.size(), 2u);
    EXPECT_GT(a.total, 0);
  }
}

TEST_F(RiskProbeTest, SegmentRiskBoundsWaypointsAndMatchesAnEdgeReference) {
  // a straight motion (the rest-to-rest spline of two waypoints follows the chord) along the
  // block's face: s1 moves the probe up by 0.09 m
  Eigen::VectorXd q0 = mean_, q1 = mean_;
  q0[1] -= 0.1;
  q1[1] += 0.1;
  const Trajectory trajectory = Line(q0, q1, 2, 0.5);
  const Eigen::MatrixXd c0 = Covariance(0.02, 4), c1 = Covariance(0.03, 5);
  RiskSettings s;
  s.estimator = RiskEstimator::kQuasiMonteCarlo;
  s.samples = 4000;
  const TrajectoryRisk risk = EstimateTrajectoryRisk(checker_, trajectory, {c0, c1}, s);
  ASSERT_EQ(risk.waypoint.size(), 2u);
  ASSERT_EQ(risk.segment.size(), 1u);
  EXPECT_GE(risk.segment[0], std::max(risk.waypoint[0], risk.waypoint[1]));
  EXPECT_EQ(risk.total, risk.segment[0]);

  // independent reference: both ends from one normal draw, CheckEdge between them
  const Eigen::MatrixXd l0 = c0.llt().matrixL(), l1 = c1.llt().matrixL();
  std::mt19937_64 rng(17);
  std::normal_distribution<double> normal;
  const int n = 20000;
  int hits = 0;
  Eigen::VectorXd y(7);
  for (int k = 0; k < n; ++k) {
    for (int i = 0; i < 7; ++i) y[i] = normal(rng);
    hits += !checker_.CheckEdge(q0 + l0 * y, q1 + l1 * y, s.edge_resolution).valid;
  }
  const double ref = static_cast<double>(hits) / n;
  EXPECT_NEAR(risk.segment[0], ref, 2.576 * std::sqrt(ref * (1 - ref) * (1.0 / 4000 + 1.0 / n)));

  // discrete mode: the sum of waypoint risks, no segments
  s.mode = RiskMode::kDiscrete;
  const TrajectoryRisk discrete = EstimateTrajectoryRisk(checker_, trajectory, {c0, c1}, s);
  EXPECT_TRUE(discrete.segment.empty());
  EXPECT_EQ(discrete.waypoint, risk.waypoint);
  EXPECT_DOUBLE_EQ(discrete.total, risk.waypoint[0] + risk.waypoint[1]);
}

TEST_F(RiskProbeTest, ResultDoesNotDependOnThreads) {
  Path path = {mean_ + Eigen::VectorXd::Constant(7, -0.08), mean_,
               mean_ + Eigen::VectorXd::Constant(7, 0.06)};
  const Trajectory trajectory = TimeParameterize(path, 0.4);
  const std::vector<Eigen::MatrixXd> covariances = {Covariance(0.02, 6), Covariance(0.04, 7),
                                                    Covariance(0.03, 8)};
  for (auto estimator : {RiskEstimator::kGaussHermite, RiskEstimator::kMonteCarlo,
                         RiskEstimator::kQuasiMonteCarlo}) {
    RiskSettings s;
    s.estimator = estimator;
    const TrajectoryRisk one = EstimateTrajectoryRisk(checker_, trajectory, covariances, s, {1});
    const TrajectoryRisk two = EstimateTrajectoryRisk(checker_, trajectory, covariances, s, {2});
    const TrajectoryRisk three =
        EstimateTrajectoryRisk(checker_, trajectory, covariances, s, {3});
    ExpectSameRisk(one, two, ToString(estimator));
    ExpectSameRisk(one, three, ToString(estimator));
    EXPECT_EQ(one.collision_checks, two.collision_checks);
    EXPECT_GT(one.total, 0);
    EXPECT_EQ(WaypointRisk(checker_, mean_, covariances[1], s, {2}), one.waypoint[1]);
  }
}

// the time inside the checks and queries is part of the estimate's time: on one thread at most
// all of it, and more than nothing where there are queries
TEST_F(RiskProbeTest, QuerySecondsArePartOfTheEstimate) {
  Path path = {mean_ + Eigen::VectorXd::Constant(7, -0.08), mean_};
  const Trajectory trajectory = TimeParameterize(path, 0.4);
  const std::vector<Eigen::MatrixXd> covariances = {Covariance(0.02, 6), Covariance(0.04, 7)};
  const TrajectoryRisk risk = EstimateTrajectoryRisk(checker_, trajectory, covariances, {}, {1});
  ASSERT_GT(risk.collision_checks + risk.distance_queries, 0);
  EXPECT_GT(risk.query_seconds, 0);
  EXPECT_LE(risk.query_seconds, risk.seconds);
}

TEST_F(RiskProbeTest, BadInputThrows) {
  const Eigen::MatrixXd covariance = Covariance(0.02, 1);
  RiskSettings s;
  auto expect_error = [&](const Eigen::VectorXd& mean, const Eigen::MatrixXd& cov,
                          const RiskSettings& settings, const std::string& part) {
    try {
      WaypointRisk(checker_, mean, cov, settings);
      ADD_FAILURE() << "no error; expected one mentioning '" << part << "'";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  expect_error(Eigen::VectorXd::Zero(6), covariance, s, "mean");
  expect_error(mean_, Eigen::MatrixXd::Identity(6, 6), s, "must be 7 x 7");
  Eigen::MatrixXd asymmetric = covariance;
  asymmetric(0, 1) += 1e-4;
  expect_error(mean_, asymmetric, s, "not symmetric");
  Eigen::MatrixXd indefinite = covariance;
  indefinite(3, 3) = -1e-4;
  expect_error(mean_, indefinite, s, "not positive semi-definite");
  Eigen::MatrixXd nan = covariance;
  nan(2, 2) = NAN;
  expect_error(mean_, nan, s, "non-finite");
  // a tiny rounding-level negative eigenvalue is accepted
  Eigen::MatrixXd rounding = Eigen::MatrixXd::Zero(7, 7);
  rounding(0, 0) = 1e-4;
  rounding(1, 1) = -1e-16;
  EXPECT_NO_THROW(WaypointRisk(checker_, mean_, rounding, s));
  for (int nodes : {0, 21}) {
    RiskSettings bad;
    bad.estimator = RiskEstimator::kGaussHermite;
    bad.nodes = nodes;
    expect_error(mean_, covariance, bad, "nodes");
  }
  RiskSettings bad;
  bad.samples = -1;
  expect_error(mean_, covariance, bad, "samples");
  bad = {};
  bad.estimator = RiskEstimator::kMonteCarlo;
  bad.samples = 0;
  bad.nodes = 8;  // 8^7 samples
  expect_error(mean_, covariance, bad, "samples");
  bad = {};
  bad.edge_resolution = 0;
  expect_error(mean_, covariance, bad, "edge_resolution");
  try {
    WaypointRisk(checker_, mean_, covariance, {}, {-1});
    ADD_FAILURE() << "no error for -1 threads";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("context.threads must be in 0..1024, got -1"),
              std::string::npos) << e.what();
  }

  EXPECT_THROW(RiskEstimatorFromString("gauss"), Error);
  EXPECT_THROW(RiskEstimatorFromString(""), Error);
  EXPECT_THROW(RiskModeFromString("continous"), Error);
  for (auto e : {RiskEstimator::kGaussHermite, RiskEstimator::kMonteCarlo,
                 RiskEstimator::kQuasiMonteCarlo}) {
    EXPECT_EQ(RiskEstimatorFromString(ToString(e)), e);
  }
  for (auto m : {RiskMode::kDiscrete, RiskMode::kContinuous}) {
    EXPECT_EQ(RiskModeFromString(ToString(m)), m);
  }

  // trajectories: covariance count, and continuous mode without velocities
  const Trajectory trajectory = Line(mean_, mean_ + Eigen::VectorXd::Constant(7, 0.1), 3, 0.5);
  EXPECT_THROW(EstimateTrajectoryRisk(checker_, trajectory, {covariance, covariance}, s), Error);
  Trajectory bare;
  bare.q = trajectory.q;
  EXPECT_THROW(EstimateTrajectoryRisk(checker_, bare, {covariance, covariance, covariance}, s),
               Error);
  s.mode = RiskMode::kDiscrete;
  EXPECT_NO_THROW(
      EstimateTrajectoryRisk(checker_, bare, {covariance, covariance, covariance}, s));
}

}  // namespace
}  // namespace pchekov
