#include "pchekov/robot.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "pchekov/error.h"
#include "test_util.h"

namespace pchekov {
namespace {

using test::ProbeArmXml;
using test::TempFile;

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Robot, MissingFileNamesThePath) {
  const std::string message = ErrorOf([] { Robot::Load("/nonexistent/scene.xml"); });
  EXPECT_NE(message.find("/nonexistent/scene.xml"), std::string::npos) << message;
}

TEST(Robot, MalformedXmlIncludesMuJoCoMessage) {
  TempFile file("<mujoco><worldbody><body></worldbody>");
  const std::string message = ErrorOf([&] { Robot::Load(file.path()); });
  EXPECT_NE(message.find(file.path()), std::string::npos) << message;
  EXPECT_NE(message.find("XML"), std::string::npos) << message;
}

TEST(Robot, SceneWithoutArmJointsNamesTheJoint) {
  TempFile file("<mujoco><worldbody><geom type='sphere' size='0.1'/></worldbody></mujoco>");
  const std::string message = ErrorOf([&] { Robot::Load(file.path()); });
  EXPECT_NE(message.find("right_s0"), std::string::npos) << message;
  EXPECT_NE(ErrorOf([&] { Robot::Load(TempFile(ProbeArmXml("type='sphere' size='0.1'", "")).path(), "left"); })
                .find("left_s0"),
            std::string::npos);
}

TEST(Robot, FindsJointsLimitsAndHome) {
  TempFile file(ProbeArmXml("type='sphere' size='0.05'", ""));
  const Robot robot = Robot::Load(file.path());
  ASSERT_EQ(robot.dof(), 7);
  EXPECT_EQ(robot.joint_names()[0], "right_s0");
  EXPECT_EQ(robot.joint_names()[6], "right_w2");
  EXPECT_DOUBLE_EQ(robot.lower_limits()[1], -1.5);
  EXPECT_DOUBLE_EQ(robot.upper_limits()[2], 3.0);
  EXPECT_DOUBLE_EQ(robot.velocity_limits()[3], 1.5);
  EXPECT_EQ(robot.HomeArm(), Eigen::VectorXd::Zero(7));
  EXPECT_TRUE(robot.IsArmBody(mj_name2id(robot.model(), mjOBJ_BODY, "l7")));
  EXPECT_FALSE(robot.IsArmBody(0));
}

TEST(Robot, TorqueLimitsSumTheJointsLimitedMotors) {
  std::string xml = ProbeArmXml("type='sphere' size='0.05'", "");
  xml.replace(xml.find("</mujoco>"), 9, R"(<actuator>
    <motor joint="right_s0" gear="2" ctrlrange="-3 5"/>
    <motor joint="right_s1" ctrlrange="-4 4"/>
    <motor joint="right_s1" gear="-1" ctrlrange="-4 4"/>
    <motor joint="right_e0" ctrllimited="false"/>
    <motor joint="right_e0" ctrlrange="-1 1"/>
  </actuator></mujoco>)");
  TempFile file(xml);
  const Robot robot = Robot::Load(file.path());
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_DOUBLE_EQ(robot.torque_limits()[0], 6.0);  // gear 2 times the smaller end, 3
  EXPECT_DOUBLE_EQ(robot.torque_limits()[1], 8.0);  // two motors, |gear| 1 each
  EXPECT_EQ(robot.torque_limits()[2], inf);         // one of its motors is unlimited
  EXPECT_EQ(robot.torque_limits()[3], inf);         // no motor
}

TEST(Robot, BaxterTorqueLimitsAreTheUrdfEfforts) {
  const Robot robot = Robot::Load(test::SourcePath("scenes/tabletop_pole.xml"));
  const double expected[] = {50, 100, 50, 50, 15, 15, 15};  // baxter.urdf, right arm
  for (int i = 0; i < 7; ++i) EXPECT_DOUBLE_EQ(robot.torque_limits()[i], expected[i]) << i;
}

TEST(Robot, ModelHashIdentifiesTheCompiledScene) {
  TempFile a(ProbeArmXml("type='sphere' size='0.05'", ""));
  TempFile b(ProbeArmXml("type='sphere' size='0.05'", ""));
  TempFile c(ProbeArmXml("type='sphere' size='0.06'", ""));
  const std::string hash = Robot::Load(a.path()).model_hash();
  EXPECT_EQ(hash.size(), 16u);
  EXPECT_EQ(Robot::Load(a.path()).model_hash(), hash);  // stable across loads
  EXPECT_EQ(Robot::Load(b.path()).model_hash(), hash);  // same scene, other file
  EXPECT_NE(Robot::Load(c.path()).model_hash(), hash);  // a changed geom
}

TEST(Robot, CheckConfigurationRejectsBadValues) {
  TempFile file(ProbeArmXml("type='sphere' size='0.05'", ""));
  const Robot robot = Robot::Load(file.path());
  Eigen::VectorXd q = Eigen::VectorXd::Zero(7);
  EXPECT_NO_THROW(robot.CheckConfiguration(q, "start"));
  EXPECT_NE(ErrorOf([&] { robot.CheckConfiguration(Eigen::VectorXd::Zero(6), "start"); })
                .find("expected 7 joint values, got 6"),
            std::string::npos);
  q[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(ErrorOf([&] { robot.CheckConfiguration(q, "goal"); }).find("goal: joint right_e0 is not finite"),
            std::string::npos);
  q[2] = std::numeric_limits<double>::infinity();
  EXPECT_NE(ErrorOf([&] { robot.CheckConfiguration(q, "goal"); }).find("not finite"), std::string::npos);
  q[2] = 0;
  q[1] = 1.6;
  const std::string message = ErrorOf([&] { robot.CheckConfiguration(q, "goal"); });
  EXPECT_NE(message.find("right_s1 = 1.6 rad is outside its limits [-1.5, 1.5]"), std::string::npos)
      << message;
}

TEST(Robot, JacobianMatchesFiniteDifferencesOfForwardKinematics) {
  TempFile file(ProbeArmXml("type='sphere' size='0.05'", ""));
  const Robot robot = Robot::Load(file.path());
  DataPtr d = robot.MakeData();
  std::mt19937_64 rng(5);
  for (int k = 0; k < 20; ++k) {
    Eigen::VectorXd q(7);
    for (int i = 0; i < 7; ++i) q[i] = std::uniform_real_distribution<double>(-1.4, 1.4)(rng);
    const Matrix6Xd J = robot.EndEffectorJacobian(d.get(), q);
    const double h = 1e-6;
    for (int i = 0; i < 7; ++i) {
      Eigen::VectorXd qp = q, qm = q;
      qp[i] += h;
      qm[i] -= h;
      const Eigen::Isometry3d Xp = robot.EndEffectorPose(d.get(), qp);
      const Eigen::Isometry3d Xm = robot.EndEffectorPose(d.get(), qm);
      const Eigen::Vector3d v = (Xp.translation() - Xm.translation()) / (2 * h);
      // angular velocity from the rotation difference: R_p R_m^T = exp([w] 2h)
      const Eigen::AngleAxisd aa(Xp.linear() * Xm.linear().transpose());
      const Eigen::Vector3d w = aa.axis() * aa.angle() / (2 * h);
      EXPECT_LT((J.col(i).head<3>() - v).norm(), 1e-6);
      EXPECT_LT((J.col(i).tail<3>() - w).norm(), 1e-6);
    }
  }
}

}  // namespace
}  // namespace pchekov
