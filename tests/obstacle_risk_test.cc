// Risk estimates with an uncertain obstacle (Robot::uncertain_obstacles): the obstacle's pose
// sampled jointly with the arm's deviation, against brute-force Monte Carlo on a copy of the
// model with the obstacle's body moved (MuJoCo's own kinematics and collision).
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>
#include <string>

#include "pchekov/error.h"
#include "pchekov/lqg.h"
#include "pchekov/risk.h"
#include "random_covariance.h"
#include "test_util.h"

namespace pchekov {
namespace {

using test::ProbeArmXml;
using test::TempFile;

constexpr double kPositionStd = 0.03, kYawStd = 0.3;

// the probe arm of risk_test.cc's RiskProbeTest beside its block, the block a body whose pose
// is uncertain (or, with `uncertain` false, known)
std::string BlockScene(bool uncertain) {
  return ProbeArmXml(R"(type="sphere" size="0.05" pos="0.05 0 0")", R"(
    <body name="block_body" pos="0.45 0.18 0.1">
      <geom name="block" type="box" pos="0.02 0 0" size="0.1 0.1 0.1"/>
    </body>
)", uncertain ? R"(
    <numeric name="pchekov:obstacle:block_body:position_std" data="0.03"/>
    <numeric name="pchekov:obstacle:block_body:yaw_std" data="0.3"/>
)" : "");
}

// c(q) with the block moved by dp and turned by yaw about world z: a model copy whose body
// pose is changed, and mj_kinematics + mj_collision
class MovedBlock {
 public:
  explicit MovedBlock(const Robot& robot)
      : robot_(robot),
        m_(mj_copyModel(nullptr, robot.model()), mj_deleteModel),
        d_(mj_makeData(m_.get()), mj_deleteData),
        body_(mj_name2id(m_.get(), mjOBJ_BODY, "block_body")) {
    mju_copy3(pos_, m_->body_pos + 3 * body_);
    mju_copy4(quat_, m_->body_quat + 4 * body_);
  }

  bool Collides(const Eigen::VectorXd& q, const Eigen::Vector3d& dp, double yaw) {
    for (int i = 0; i < 3; ++i) m_->body_pos[3 * body_ + i] = pos_[i] + dp[i];
    mjtNum turn[4];
    const mjtNum z[3] = {0, 0, 1};
    mju_axisAngle2Quat(turn, z, yaw);
    mju_mulQuat(m_->body_quat + 4 * body_, turn, quat_);
    mju_copy(d_->qpos, robot_.home_qpos().data(), m_->nq);
    robot_.SetArm(d_.get(), q);
    mj_kinematics(m_.get(), d_.get());
    mj_collision(m_.get(), d_.get());
    for (int i = 0; i < d_->ncon; ++i) {
      if (robot_.IsArmBody(m_->geom_bodyid[d_->contact[i].geom1]) ||
          robot_.IsArmBody(m_->geom_bodyid[d_->contact[i].geom2])) {
        return true;
      }
    }
    return false;
  }

 private:
  const Robot& robot_;
  ModelPtr m_;
  DataPtr d_;
  int body_;
  mjtNum pos_[3], quat_[4];
};

// a draw of the block's pose
struct BlockDraw {
  Eigen::Vector3d dp;
  double yaw = 0;
};
BlockDraw DrawBlock(std::mt19937_64& rng, double scale = 1) {
  std::normal_distribution<double> normal;
  BlockDraw b;
  for (int i = 0; i < 3; ++i) b.dp[i] = scale * kPositionStd * normal(rng);
  b.yaw = scale * kYawStd * normal(rng);
  return b;
}

Eigen::VectorXd StandardNormal(std::mt19937_64& rng, int n) {
  std::normal_distribution<double> normal;
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v[i] = normal(rng);
  return v;
}

Trajectory Line(const Eigen::VectorXd& q0, const Eigen::VectorXd& q1, int count, double dt) {
  Path path;
  for (int k = 0; k < count; ++k) path.push_back(q0 + (q1 - q0) * k / (count - 1.0));
  return TimeParameterize(path, dt);
}

class ObstacleRiskTest : public ::testing::Test {
 protected:
  ObstacleRiskTest()
      : file_(BlockScene(true)), robot_(Robot::Load(file_.path())), checker_(robot_) {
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

// 3.5 standard errors of the difference of two independent estimates
double Tolerance(double p, int n1, int n2) {
  return 3.5 * std::sqrt(std::max(p * (1 - p), 1e-4) * (1.0 / n1 + 1.0 / n2));
}

TEST_F(ObstacleRiskTest, WaypointRiskMatchesBruteForceWithTheObstacleDrawn) {
  ASSERT_EQ(checker_.obstacle_inputs(), 4);
  const Eigen::MatrixXd covariance = Covariance(0.02, 1);
  const Eigen::MatrixXd l = covariance.llt().matrixL();
  MovedBlock moved(robot_);
  std::mt19937_64 rng(7);
  const int n = 20000;
  int hits = 0, nominal_hits = 0;
  for (int k = 0; k < n; ++k) {
    const Eigen::VectorXd q = mean_ + l * StandardNormal(rng, 7);
    const BlockDraw b = DrawBlock(rng);
    hits += moved.Collides(q, b.dp, b.yaw);
    nominal_hits += moved.Collides(q, Eigen::Vector3d::Zero(), 0);
  }
  const double brute = static_cast<double>(hits) / n, nominal = static_cast<double>(nominal_hits) / n;
  std::printf("waypoint: brute force %.4f with the block drawn, %.4f at its nominal pose\n", brute,
              nominal);
  ASSERT_GT(std::abs(brute - nominal), Tolerance(brute, n, n));  // the obstacle model matters
  for (auto estimator : {RiskEstimator::kMonteCarlo, RiskEstimator::kQuasiMonteCarlo}) {
    RiskSettings s;
    s.estimator = estimator;
    s.samples = 8000;
    const double p = WaypointRisk(checker_, mean_, covariance, s);
    EXPECT_NEAR(p, brute, Tolerance(brute, n, s.samples)) << ToString(estimator);
  }
  // a zero covariance still samples the obstacle
  RiskSettings s;
  s.samples = 4000;
  int fixed_hits = 0;
  for (int k = 0; k < n; ++k) {
    const BlockDraw b = DrawBlock(rng);
    fixed_hits += moved.Collides(mean_, b.dp, b.yaw);
  }
  const double fixed = static_cast<double>(fixed_hits) / n;
  EXPECT_NEAR(WaypointRisk(checker_, mean_, Eigen::MatrixXd::Zero(7, 7), s), fixed,
              Tolerance(fixed, n, s.samples));
}

// one draw per node, the same along its segment: both ends and the motion between them
TEST_F(ObstacleRiskTest, SegmentRiskMatchesBruteForceWithOneDrawPerMotion) {
  Eigen::VectorXd q0 = mean_, q1 = mean_;
  q0[1] -= 0.1;
  q1[1] += 0.1;
  const Trajectory trajectory = Line(q0, q1, 2, 0.5);
  const Eigen::MatrixXd c0 = Covariance(0.02, 4), c1 = Covariance(0.03, 5);
  const Eigen::MatrixXd l0 = c0.llt().matrixL(), l1 = c1.llt().matrixL();
  MovedBlock moved(robot_);
  std::mt19937_64 rng(17);
  const int n = 6000, states = 100;
  int hits = 0;
  for (int k = 0; k < n; ++k) {
    const Eigen::VectorXd y = StandardNormal(rng, 7);
    const Eigen::VectorXd a = q0 + l0 * y, b = q1 + l1 * y;
    const BlockDraw draw = DrawBlock(rng);
    for (int i = 0; i <= states; ++i) {
      if (moved.Collides(a + (b - a) * i / states, draw.dp, draw.yaw)) {
        ++hits;
        break;
      }
    }
  }
  const double brute = static_cast<double>(hits) / n;
  RiskSettings s;
  s.samples = 4000;
  const TrajectoryRisk risk = EstimateTrajectoryRisk(checker_, trajectory, {c0, c1}, s);
  std::printf("segment: %.4f, brute force %.4f\n", risk.segment[0], brute);
  ASSERT_EQ(risk.segment.size(), 1u);
  EXPECT_GE(risk.segment[0], std::max(risk.waypoint[0], risk.waypoint[1]));
  EXPECT_NEAR(risk.segment[0], brute, Tolerance(brute, n, s.samples));
}

// the clearance shortcut stays exact with the obstacle drawn, and threads change nothing
TEST_F(ObstacleRiskTest, ShortcutAndThreadsChangeNoEstimate) {
  Path path = {mean_ + Eigen::VectorXd::Constant(7, -0.1), mean_,
               mean_ + Eigen::VectorXd::Constant(7, 0.05)};
  path[1][0] -= 0.05;
  const Trajectory trajectory = TimeParameterize(path, 0.5);
  const std::vector<Eigen::MatrixXd> covariances = {Covariance(0.01, 1), Covariance(0.015, 2),
                                                    Covariance(0.012, 3)};
  for (auto estimator : {RiskEstimator::kMonteCarlo, RiskEstimator::kQuasiMonteCarlo}) {
    RiskSettings on, off;
    on.estimator = off.estimator = estimator;
    on.samples = off.samples = 256;
    off.shortcut = false;
    const TrajectoryRisk a = EstimateTrajectoryRisk(checker_, trajectory, covariances, on, {1});
    const TrajectoryRisk b = EstimateTrajectoryRisk(checker_, trajectory, covariances, off, {1});
    const TrajectoryRisk c = EstimateTrajectoryRisk(checker_, trajectory, covariances, on, {2});
    EXPECT_EQ(a.waypoint, b.waypoint) << ToString(estimator);
    EXPECT_EQ(a.segment, b.segment) << ToString(estimator);
    EXPECT_EQ(a.waypoint, c.waypoint) << ToString(estimator);
    EXPECT_EQ(a.segment, c.segment) << ToString(estimator);
    EXPECT_EQ(a.collision_checks, c.collision_checks);
    EXPECT_GT(a.total, 0);
  }
}

// with obstacle_uncertainty off the checker treats the block as known: the estimates of the
// scene that declares no uncertainty, to the bit
TEST_F(ObstacleRiskTest, WithoutTheObstacleModelTheBlockIsKnown) {
  CollisionSettings known;
  known.obstacle_uncertainty = false;
  const CollisionChecker nominal_checker(robot_, known);
  EXPECT_EQ(nominal_checker.obstacle_inputs(), 0);
  EXPECT_TRUE(nominal_checker.ObstacleShiftFor(nullptr).empty());
  TempFile plain_file(BlockScene(false));
  const Robot plain(Robot::Load(plain_file.path()));
  const CollisionChecker plain_checker(plain);
  const Eigen::MatrixXd covariance = Covariance(0.02, 1);
  for (auto estimator : {RiskEstimator::kGaussHermite, RiskEstimator::kQuasiMonteCarlo}) {
    RiskSettings s;
    s.estimator = estimator;
    const double a = WaypointRisk(nominal_checker, mean_, covariance, s);
    EXPECT_EQ(a, WaypointRisk(plain_checker, mean_, covariance, s)) << ToString(estimator);
    if (estimator == RiskEstimator::kQuasiMonteCarlo) {
      EXPECT_NE(a, WaypointRisk(checker_, mean_, covariance, s));
    }
  }
}

TEST_F(ObstacleRiskTest, GaussHermiteRefusesUncertainObstacles) {
  RiskSettings s;
  s.estimator = RiskEstimator::kGaussHermite;
  try {
    WaypointRisk(checker_, mean_, Covariance(0.02, 1), s);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("uncertain obstacles"), std::string::npos) << e.what();
  }
}

Eigen::MatrixXd SquareRoot(const Eigen::MatrixXd& C) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(C);
  return eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
}

// motion_risk_test.cc's brute force (the linear closed loop simulated here, the true state
// checked every `step` seconds) with one block pose drawn per motion
double BruteForceMotionRisk(const Robot& robot, const Trajectory& trajectory,
                            const LqgResult& lqg, int samples, double step, std::uint64_t seed) {
  const int n = 14, m = static_cast<int>(lqg.N.rows()), J = lqg.control_steps();
  const Eigen::MatrixXd sqrt_m = SquareRoot(lqg.M), sqrt_n = SquareRoot(lqg.N);
  const Eigen::MatrixXd sqrt_p0 = SquareRoot(lqg.P[0]);
  std::mt19937_64 rng(seed);
  MovedBlock moved(robot);
  int hits = 0;
  for (int s = 0; s < samples; ++s) {
    Eigen::MatrixXd y(2 * n, J);
    Eigen::VectorXd x = sqrt_p0 * StandardNormal(rng, n), xh = Eigen::VectorXd::Zero(n);
    for (int t = 0; t < J; ++t) {
      if (t > 0) {
        const Eigen::VectorXd u = lqg.L[t - 1] * xh;
        x = lqg.A * x + lqg.B * u + sqrt_m * StandardNormal(rng, n);
        const Eigen::VectorXd z = lqg.H[t] * x + sqrt_n * StandardNormal(rng, m);
        const Eigen::VectorXd prior = lqg.A * xh + lqg.B * u;
        xh = prior + lqg.K[t] * (z - lqg.H[t] * prior);
      }
      y.col(t) << x, xh;
    }
    const BlockDraw draw = DrawBlock(rng);
    for (double time = 0; time <= trajectory.duration() + 1e-12; time += step) {
      const Eigen::VectorXd q = Sample(trajectory, time).q + lqg.DeviationAt(y, time).head(7);
      if (moved.Collides(q, draw.dp, draw.yaw)) {
        ++hits;
        break;
      }
    }
  }
  return static_cast<double>(hits) / samples;
}

TEST_F(ObstacleRiskTest, MotionRiskMatchesBruteForceWithOneDrawPerMotion) {
  NoiseModel noise = NoiseModel::Default(7);
  noise.initial_position_std.setConstant(0.02);
  noise.initial_velocity_std.setConstant(0.01);
  noise.acceleration_psd.setConstant(0.005);
  Eigen::VectorXd q0 = mean_, q1 = mean_;
  q0[1] -= 0.1;
  q1[1] += 0.1;
  const Trajectory trajectory = Line(q0, q1, 3, 0.25);
  const LqgResult lqg = ComputeLqgMp(robot_, trajectory, noise, {});
  const int brute_samples = 4000;
  const double brute = BruteForceMotionRisk(robot_, trajectory, lqg, brute_samples, 0.002, 11);
  ASSERT_GT(brute, 0.05);
  ASSERT_LT(brute, 0.95);
  for (auto estimator : {RiskEstimator::kMonteCarlo, RiskEstimator::kQuasiMonteCarlo}) {
    MotionRiskSettings s;
    s.estimator = estimator;
    s.samples = 4000;
    s.replicates = 20;
    s.seed = 5;
    const MotionRisk r = EstimateMotionRisk(checker_, trajectory, lqg, s);
    std::printf("motion %s: %.4f [%.4f, %.4f], brute force %.4f\n", ToString(estimator).c_str(),
                r.estimate, r.lower, r.upper, brute);
    EXPECT_NEAR(r.estimate, brute, Tolerance(brute, brute_samples, s.samples))
        << ToString(estimator);
    const MotionRisk two = EstimateMotionRisk(checker_, trajectory, lqg, s, Context(2));
    EXPECT_EQ(r.collisions, two.collisions);
    EXPECT_EQ(r.collision_checks, two.collision_checks);
    s.shortcut = false;
    s.samples = 400;
    const MotionRisk off = EstimateMotionRisk(checker_, trajectory, lqg, s);
    s.shortcut = true;
    const MotionRisk on = EstimateMotionRisk(checker_, trajectory, lqg, s);
    EXPECT_EQ(on.collisions, off.collisions) << ToString(estimator);
  }
}

}  // namespace
}  // namespace pchekov
