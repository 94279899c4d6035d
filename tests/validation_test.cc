#include "pchekov/validation.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <nlohmann/json.hpp>

#include "pchekov/error.h"
#include "test_util.h"

namespace pchekov {
namespace {

using test::ProbeArmXml;
using test::TempFile;

// the inline probe arm with a joint motor on every joint (ctrlrange in N m, 0: unlimited) and a
// world sphere obstacle at `obstacle` (x y z, m) of radius 0.05
std::string MotorArmXml(double ctrlrange, const std::string& obstacle) {
  std::string xml = ProbeArmXml("type=\"sphere\" size=\"0.02\"",
                                "<geom name=\"ball\" type=\"sphere\" size=\"0.05\" pos=\"" +
                                    obstacle + "\"/>");
  std::string motors = "  <actuator>\n";
  for (const char* j : {"s0", "s1", "e0", "e1", "w0", "w1", "w2"}) {
    motors += std::string("    <motor joint=\"right_") + j + "\" gear=\"1\"" +
              (ctrlrange > 0 ? " ctrllimited=\"true\" ctrlrange=\"-" + std::to_string(ctrlrange) +
                                   " " + std::to_string(ctrlrange) + "\""
                             : std::string()) +
              "/>\n";
  }
  motors += "  </actuator>\n";
  const size_t at = xml.find("  <keyframe>");
  xml.insert(at, motors);
  return xml;
}

Trajectory ProbeTrajectory(int T, double dt) {
  Eigen::VectorXd a(7), b(7);
  a << 0.3, -0.4, 0.5, 0.8, -0.6, 0.7, 0.2;
  b << -0.2, 0.1, -0.1, 1.0, 0.2, 0.2, -0.3;
  return TimeParameterize(Resample({a, b}, T), dt);
}

// the probe geom's centre at arm configuration q (world, m)
Eigen::Vector3d ProbeCentre(const Robot& robot, mjData* d, const Eigen::VectorXd& q) {
  const int g = mj_name2id(robot.model(), mjOBJ_GEOM, "probe");
  robot.SetArm(d, q);
  mj_kinematics(robot.model(), d);
  return Eigen::Vector3d(d->geom_xpos[3 * g], d->geom_xpos[3 * g + 1], d->geom_xpos[3 * g + 2]);
}

// a ball position (MJCF string) next to the probe at the trajectory's middle waypoint, along the
// principal axis of the probe's predicted spread across the path there (LQG-MP with the default
// noise), with a clearance of one predicted std between the 0.05 m ball and the 0.02 m probe
std::string BallNearMiddle(const Robot& robot, const Trajectory& traj) {
  DataPtr d = robot.MakeData();
  const int middle = traj.size() / 2;
  const LqgResult lqg = ComputeLqgMp(robot, traj, NoiseModel::Default(7));
  Eigen::Matrix<double, 3, 7> J;
  for (int i = 0; i < 7; ++i) {
    Eigen::VectorXd qp = traj.q[middle], qm = traj.q[middle];
    qp[i] += 1e-6;
    qm[i] -= 1e-6;
    J.col(i) = (ProbeCentre(robot, d.get(), qp) - ProbeCentre(robot, d.get(), qm)) / 2e-6;
  }
  // the spread across the path (tangent projected out)
  const Eigen::Matrix3d C = J * lqg.PositionCovariance(middle) * J.transpose();
  const Eigen::Vector3d tangent = (ProbeCentre(robot, d.get(), traj.q[middle + 1]) -
                                   ProbeCentre(robot, d.get(), traj.q[middle - 1]))
                                      .normalized();
  const Eigen::Matrix3d across = Eigen::Matrix3d::Identity() - tangent * tangent.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(across * C * across);
  const Eigen::Vector3d axis = eig.eigenvectors().col(2);
  const double sigma = std::sqrt(axis.dot(C * axis));
  const Eigen::Vector3d p = ProbeCentre(robot, d.get(), traj.q[middle]);
  // the side that stays farther from the other waypoints
  Eigen::Vector3d best = p;
  double best_clearance = -1;
  for (double sign : {-1.0, 1.0}) {
    const Eigen::Vector3d ball = p + sign * (0.07 + sigma) * axis;
    double clearance = 1e9;
    for (int t = 0; t < traj.size(); ++t) {
      if (t != middle) {
        clearance = std::min(clearance, (ProbeCentre(robot, d.get(), traj.q[t]) - ball).norm());
      }
    }
    if (clearance > best_clearance) best_clearance = clearance, best = ball;
  }
  return std::to_string(best.x()) + " " + std::to_string(best.y()) + " " +
         std::to_string(best.z());
}

constexpr int kWaypoints = 8;

struct Fixture {
  Robot robot;
  Trajectory traj;
  ValidationReport report;
};

// a validation of the default noise model along a probe-arm trajectory whose probe passes
// one predicted std from a ball at the middle waypoint
const Fixture& Validated() {
  static const Fixture* f = [] {
    const TempFile probe(MotorArmXml(0, "5 5 5"));
    const Robot free_arm = Robot::Load(probe.path());
    const Trajectory traj = ProbeTrajectory(kWaypoints, 0.1);
    const TempFile file(MotorArmXml(0, BallNearMiddle(free_arm, traj)));
    Robot robot = Robot::Load(file.path());
    ValidationSettings s;
    s.runs = 1000;
    s.seed = 3;
    ValidationReport report =
        ValidateModels(robot, traj, NoiseModel::Default(7), LqgSettings{}, {}, s, {2});
    return new Fixture{std::move(robot), traj, std::move(report)};
  }();
  return *f;
}

TEST(Validation, PredictedAndEmpiricalCovariancesAgree) {
  const ValidationReport& r = Validated().report;
  ASSERT_EQ(static_cast<int>(r.distribution.waypoints.size()), kWaypoints);
  for (size_t t = 0; t < r.distribution.waypoints.size(); ++t) {
    const DistributionWaypoint& w = r.distribution.waypoints[t];
    EXPECT_EQ(w.runs, 1000);
    // the stated bound: twice the sampling level of a 1000-run covariance plus 5%
    EXPECT_NEAR(w.covariance_bound, 2 * w.covariance_sampling + 0.05, 1e-12);
    EXPECT_LE(w.covariance_error, w.covariance_bound) << "t " << t;
    EXPECT_GE(w.nees, w.nees_lower - 0.1 * 14) << "t " << t;
    EXPECT_LE(w.nees, w.nees_upper + 0.1 * 14) << "t " << t;
    EXPECT_NEAR(w.position_std_empirical, w.position_std_predicted,
                0.1 * w.position_std_predicted)
        << "t " << t;
    EXPECT_TRUE(w.ok) << "t " << t;
  }
  EXPECT_TRUE(r.distribution.ok);
}

// per physics step, computed torque makes the full model a double integrator; held over an
// interval of n semi-implicit Euler steps it differs from LQG-MP's B only in the position rows,
// dT^2/2 (1 + 1/n) instead of dT^2/2: a relative error of (dT^2 / 2n) / sqrt(dT^2 + dT^4/4)
TEST(Validation, DynamicsMatchDoubleIntegratorUpToEulerDiscretization) {
  const ValidationReport& r = Validated().report;
  const DynamicsValidation& dyn = r.dynamics;
  EXPECT_DOUBLE_EQ(dyn.physics_timestep, 0.002);
  ASSERT_EQ(dyn.steps_per_interval, 50);
  ASSERT_EQ(static_cast<int>(dyn.steps.size()), kWaypoints - 1);
  const double dt = 0.1, n = 50;
  const double expected_b = (dt * dt / (2 * n)) / std::sqrt(dt * dt + dt * dt * dt * dt / 4);
  for (const StepLinearization& s : dyn.steps) {
    EXPECT_LT(s.step_a_error, 1e-4) << "t " << s.waypoint;
    EXPECT_LT(s.step_b_error, 1e-4) << "t " << s.waypoint;
    EXPECT_LT(s.interval_a_error, 1e-3) << "t " << s.waypoint;
    EXPECT_NEAR(s.interval_b_error, expected_b, 0.1 * expected_b) << "t " << s.waypoint;
  }
  const IdentifiedDynamics& id = dyn.identified;
  EXPECT_EQ(id.samples, (kWaypoints - 1) * 1000);
  EXPECT_LE(id.a_error, 0.05 + 2 * id.a_sampling);
  EXPECT_LE(id.b_error, 0.05 + 2 * id.b_sampling);
  EXPECT_LE(id.m_error, 0.05 + 2 * id.m_sampling);
  EXPECT_TRUE(dyn.ok);
}

TEST(Validation, ObservationJacobianAndLinearity) {
  const ValidationReport& r = Validated().report;
  ASSERT_EQ(static_cast<int>(r.observation.waypoints.size()), kWaypoints);
  EXPECT_LT(r.observation.max_jacobian_error, 1e-6);
  // a 1-2 cm spread on a 0.4 m arm is nearly linear
  EXPECT_LT(r.observation.max_nonlinearity, 0.05);
  EXPECT_GT(r.observation.max_nonlinearity, 0);
  EXPECT_TRUE(r.observation.ok);
}

TEST(Validation, CollisionFlagsMatchCheckerAndRiskNeedsPrediction) {
  const Fixture& f = Validated();
  const RiskValidation& risk = f.report.risk;
  EXPECT_FALSE(risk.available);
  EXPECT_EQ(risk.checker_mismatches, 0);
  // the ball is near the middle waypoint only
  const int middle = f.traj.size() / 2;
  EXPECT_GT(risk.waypoints[middle].empirical.collisions, 0);
  EXPECT_EQ(risk.waypoints[0].empirical.collisions, 0);
  EXPECT_EQ(risk.waypoints.back().empirical.collisions, 0);
  EXPECT_GE(risk.discrete.rate, risk.waypoints[middle].empirical.rate);
  // one predicted std of clearance along the spread's axis: P(N(0, 1) > 1) = 0.159 for a flat
  // obstacle, a little less for the ball's curved surface
  const CollisionRate& rate = risk.waypoints[middle].empirical;
  EXPECT_GE(0.1587, rate.lower - 0.02);
  EXPECT_LE(0.1587, rate.upper + 0.02);
  ASSERT_FALSE(f.report.disagreements.empty());
  EXPECT_NE(f.report.disagreements.back().find("no predicted waypoint risks"), std::string::npos);
}

// risk calibration against a hand-made prediction: the empirical frequencies themselves pass,
// a prediction of zero where runs collide fails
TEST(Validation, RiskCalibrationFlagsWrongPrediction) {
  const Fixture& f = Validated();
  std::vector<double> empirical;
  for (const RiskWaypoint& w : f.report.risk.waypoints) empirical.push_back(w.empirical.rate);
  // fewer runs from another seed: the 1000-run frequencies predict them within the interval
  ValidationSettings s;
  s.runs = 100;
  s.seed = 4;
  const ValidationReport good =
      ValidateModels(f.robot, f.traj, NoiseModel::Default(7), LqgSettings{}, empirical, s, {2});
  ASSERT_TRUE(good.risk.available);
  const int middle = f.traj.size() / 2;
  EXPECT_TRUE(good.risk.ok);
  EXPECT_NEAR(good.risk.predicted_sum, f.report.risk.empirical_sum, 1e-12);
  std::vector<double> zero(f.traj.size(), 0.0);
  const ValidationReport bad =
      ValidateModels(f.robot, f.traj, NoiseModel::Default(7), LqgSettings{}, zero, s, {2});
  EXPECT_FALSE(bad.risk.waypoints[middle].ok);
  EXPECT_FALSE(bad.risk.ok);
  bool said = false;
  for (const std::string& d : bad.disagreements) said |= d.find("risk: the predicted") == 0;
  EXPECT_TRUE(said);
}

// motors too weak for the trajectory: computed torque saturates and the validation says so
TEST(Validation, SaturatedMotorsBreakTheDynamicsModel) {
  const TempFile file(MotorArmXml(0.01, "5 5 5"));
  const Robot robot = Robot::Load(file.path());
  ValidationSettings s;
  s.runs = 30;
  const ValidationReport r = ValidateModels(robot, ProbeTrajectory(6, 0.1),
                                            NoiseModel::Default(7), LqgSettings{}, {}, s, {1});
  EXPECT_GT(r.dynamics.max_step_error, 0.5);
  EXPECT_FALSE(r.dynamics.ok);
  EXPECT_FALSE(r.distribution.ok);
  ASSERT_FALSE(r.disagreements.empty());
  EXPECT_EQ(r.disagreements[0].find("dynamics: one physics step"), 0u) << r.disagreements[0];
}

TEST(Validation, ReportAsJsonAndText) {
  const ValidationReport& r = Validated().report;
  const nlohmann::json j = nlohmann::json::parse(ValidationToJson(r));
  EXPECT_EQ(j["waypoints"], kWaypoints);
  EXPECT_EQ(j["runs"], 1000);
  EXPECT_EQ(j["distribution"]["waypoints"].size(), static_cast<size_t>(kWaypoints));
  EXPECT_EQ(j["dynamics"]["steps"].size(), static_cast<size_t>(kWaypoints - 1));
  EXPECT_EQ(j["dynamics"]["identified"]["A"].size(), 14u);
  EXPECT_TRUE(j["risk"]["waypoints"][0]["predicted"].is_null());
  EXPECT_EQ(j["disagreements"].size(), r.disagreements.size());
  const std::string text = ValidationToText(r);
  for (const char* section : {"dynamics", "observation", "distribution", "risk", "NEES"}) {
    EXPECT_NE(text.find(section), std::string::npos) << section;
  }
}

TEST(Validation, ChiSquareQuantileMatchesTables) {
  // quantiles checked with mpmath at 50 digits (the root of the regularized lower incomplete
  // gamma function P(k / 2, x / 2) = p); they round to the tables' (Abramowitz and Stegun 26.8)
  const struct {
    double p, k, quantile;
  } known[] = {{0.95, 1, 3.8414588206941260},      {0.95, 6, 12.591587243743979},
               {0.99, 12, 26.216967305535850},     {0.05, 14, 6.5706313837893436},
               {0.95, 10, 18.307038053275147},     {0.99, 14, 29.141237740672797},
               {0.025, 14, 5.6287261030397322},    {0.975, 30, 46.979242243671157},
               {0.025, 14000, 13673.933693117301}, {0.975, 14000, 14329.854879727609},
               {0.5, 2, 1.3862943611198906}};  // 2 ln 2
  for (const auto& c : known) {
    EXPECT_NEAR(ChiSquareQuantile(c.p, c.k), c.quantile, 1e-13 * c.quantile)
        << "p " << c.p << ", k " << c.k;
  }
  EXPECT_THROW(ChiSquareQuantile(0.5, 0), Error);
  EXPECT_THROW(ChiSquareQuantile(0.5, -1), Error);
  EXPECT_THROW(ChiSquareQuantile(0.5, NAN), Error);
  EXPECT_THROW(ChiSquareQuantile(0.5, INFINITY), Error);
  EXPECT_THROW(ChiSquareQuantile(1.0, 5), Error);
  EXPECT_THROW(ChiSquareQuantile(0.0, 5), Error);
  EXPECT_THROW(ChiSquareQuantile(NAN, 5), Error);
  // extreme arguments give a quantile or a pchekov::Error, never an exception from Boost
  for (double k : {1e-300, 1e-3, 1e300}) {
    for (double p : {1e-300, 0.5, 1 - 1e-16}) {
      try {
        EXPECT_GE(ChiSquareQuantile(p, k), 0) << "p " << p << ", k " << k;
      } catch (const Error&) {
      }
    }
  }
}

TEST(Validation, SettingsErrorsNameTheField) {
  const Fixture& f = Validated();
  ValidationSettings s;
  s.runs = 10;
  try {
    ValidateModels(f.robot, f.traj, NoiseModel::Default(7), LqgSettings{}, {}, s);
    ADD_FAILURE() << "no error for runs = 10";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("runs = 10"), std::string::npos) << e.what();
  }
  s = ValidationSettings{};
  s.covariance_tolerance = -1;
  try {
    ValidateModels(f.robot, f.traj, NoiseModel::Default(7), LqgSettings{}, {}, s);
    ADD_FAILURE() << "no error for covariance_tolerance = -1";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("covariance_tolerance = -1"), std::string::npos)
        << e.what();
  }
  // the dynamics are identified between waypoints: one control step per interval only
  LqgSettings stepped;
  stepped.control_period = 0.05;  // 2 steps per 0.1 s interval
  try {
    ValidateModels(f.robot, f.traj, NoiseModel::Default(7), stepped, {}, ValidationSettings{});
    ADD_FAILURE() << "no error for control_period 0.05";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("acts 2 times per waypoint interval"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace pchekov
