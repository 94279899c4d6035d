#include "pchekov/robot.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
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

// the probe arm's XML with `from` replaced by `to` (the declaration's entries, mostly)
std::string ProbeArmWith(const std::string& from, const std::string& to,
                         const std::string& custom = "") {
  return test::ReplaceFirst(ProbeArmXml("type='sphere' size='0.1'", "", custom), from, to);
}

std::string LoadError(const std::string& xml, const std::string& arm = "") {
  TempFile file(xml);
  return ErrorOf([&] { Robot::Load(file.path(), arm); });
}

TEST(Robot, SceneWithoutArmSaysWhatToDeclare) {
  const std::string message =
      LoadError("<mujoco><worldbody><geom type='sphere' size='0.1'/></worldbody></mujoco>");
  EXPECT_NE(message.find("declares no arm"), std::string::npos) << message;
  EXPECT_NE(message.find("pchekov:arm:NAME:joints"), std::string::npos) << message;
}

TEST(Robot, BadDeclarationsNameTheEntryAndWhatToWrite) {
  const std::string joints = "data=\"right_s0 right_s1 right_e0 right_e1 right_w0 right_w1 right_w2\"";
  struct Case {
    std::string xml, arm, expected;
  };
  const std::vector<Case> cases = {
      {ProbeArmWith(joints, "data=\"right_s0 right_s1 right_e0 right_e1 right_w0 right_w1 nope\""),
       "", "pchekov:arm:right:joints: no joint 'nope'"},
      {ProbeArmWith("<joint name=\"right_e0\" axis=\"1 0 0\" range=\"-3 3\"/>",
                    "<joint name=\"right_e0\" type=\"slide\" axis=\"1 0 0\" range=\"-3 3\"/>"),
       "", "joint 'right_e0' is not a hinge"},
      {ProbeArmWith("<joint name=\"right_e0\" axis=\"1 0 0\" range=\"-3 3\"/>",
                    "<joint name=\"right_e0\" axis=\"1 0 0\"/>"),
       "", "joint 'right_e0' has no range; give it range="},
      {ProbeArmWith("</mujoco>", "<actuator><position joint=\"right_w1\" kp=\"10\"/></actuator></mujoco>"),
       "", "joint 'right_w1' is driven by 'actuator 0', which is not a torque motor"},
      {ProbeArmWith("data=\"1.5 1.5 1.5 1.5 1.5 1.5 1.5\"", "data=\"1.5 1.5 1.5 1.5 1.5 1.5\""), "",
       "add <numeric name=\"pchekov:arm:right:velocity_limits\" data=\"...\"/> with 7 velocity limits"},
      {ProbeArmWith("data=\"1.5 1.5 1.5 1.5 1.5 1.5 1.5\"", "data=\"1.5 1.5 1.5 0 1.5 1.5 1.5\""), "",
       "the limit of joint 'right_e1' is 0; velocity limits must be positive"},
      {ProbeArmWith("data=\"right_gripper\"", "data=\"tip\""), "",
       "pchekov:arm:right:end_effector: no site 'tip'"},
      {ProbeArmXml("type='sphere' size='0.1'", "",
                   "    <numeric name=\"pchekov:arm:right:approach_axis\" data=\"0 0 0\"/>\n"),
       "", "pchekov:arm:right:approach_axis: give 3 finite values, not all 0"},
      {ProbeArmWith("data=\"0.0125\"", "data=\"-1\""), "",
       "pchekov:noise:initial_position_std: value -1 must be finite and >= 0"},
      {ProbeArmWith("data=\"0.0125\"", "data=\"0.1 0.1\""), "",
       "pchekov:noise:initial_position_std: has 2 values; give 1 or 7"},
      {ProbeArmWith("<key name=\"home\"", "<key name=\"rest\""), "", "has no keyframe 'home'"},
      {ProbeArmXml("type='sphere' size='0.1'", ""), "left", "declares no arm 'left' (arms: right)"},
  };
  for (const Case& c : cases) {
    const std::string message = LoadError(c.xml, c.arm);
    EXPECT_NE(message.find(c.expected), std::string::npos) << "expected: " << c.expected << "\ngot: " << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    EXPECT_NE(message.find("Robot::Load: scene '/tmp/"), std::string::npos) << message;
  }
}

TEST(Robot, ScenesWithSeveralArmsPickOneByDeclarationOrOption) {
  // the Baxter scene declares both arms and plans with the right one unless told otherwise
  const std::string scene = test::SourcePath("scenes/tabletop_pole.xml");
  const Robot right = Robot::Load(scene);
  EXPECT_EQ(right.arm(), "right");
  EXPECT_EQ(right.declared_arms(), (std::vector<std::string>{"right", "left"}));
  EXPECT_EQ(right.title(), "Tabletop with a Pole");
  const Robot left = Robot::Load(scene, "left");
  EXPECT_EQ(left.arm(), "left");
  EXPECT_EQ(left.joint_names().front(), "left_s0");
  EXPECT_NE(left.qpos_address(), right.qpos_address());
  EXPECT_NE(left.end_effector_site(), right.end_effector_site());
  EXPECT_FALSE(left.IsArmBody(mj_name2id(left.model(), mjOBJ_BODY, "right_hand")));
  EXPECT_TRUE(left.IsArmBody(mj_name2id(left.model(), mjOBJ_BODY, "left_hand")));
  // two arms and no planning_arm: the message asks for one
  const std::string two = "<text name=\"pchekov:arm:other:joints\" data=\"right_s0\"/>\n";
  const std::string message = LoadError(ProbeArmXml("type='sphere' size='0.1'", "", two));
  EXPECT_NE(message.find("declares the arms right, other: pick one with --arm"), std::string::npos)
      << message;
}

TEST(Robot, DeclaredNoiseModelAndApproachAxis) {
  const std::string custom =
      "    <numeric name=\"pchekov:arm:right:approach_axis\" data=\"2 0 0\"/>\n";
  TempFile file(ProbeArmWith("name=\"pchekov:noise:acceleration_psd\" data=\"7.8125e-4\"",
                             "name=\"pchekov:noise:acceleration_psd\" data=\"1 2 3 4 5 6 7\"", custom));
  const Robot robot = Robot::Load(file.path());
  EXPECT_EQ(robot.approach_axis(), Eigen::Vector3d::UnitX());  // normalized
  Eigen::VectorXd psd(7);
  psd << 1, 2, 3, 4, 5, 6, 7;
  EXPECT_EQ(robot.noise().acceleration_psd, psd);
  EXPECT_EQ(robot.noise().initial_position_std, Eigen::VectorXd::Constant(7, 0.0125));
  EXPECT_EQ(robot.noise().encoder_std, 0.025);
  // the Baxter model declares the values the experiments were calibrated at
  const Robot baxter = Robot::Load(test::SourcePath("scenes/tabletop_pole.xml"));
  const NoiseModel expected = NoiseModel::Default(7);
  EXPECT_EQ(baxter.noise().initial_position_std, expected.initial_position_std);
  EXPECT_EQ(baxter.noise().initial_velocity_std, expected.initial_velocity_std);
  EXPECT_EQ(baxter.noise().acceleration_psd, expected.acceleration_psd);
  EXPECT_EQ(baxter.noise().camera_position_std, expected.camera_position_std);
  EXPECT_EQ(baxter.noise().camera_orientation_std, expected.camera_orientation_std);
  EXPECT_EQ(baxter.noise().encoder_std, expected.encoder_std);
}

TEST(Robot, SetNoiseReplacesTheModelOrRefusesItUnchanged) {
  Robot robot = Robot::Load(test::SourcePath("scenes/tabletop_pole.xml"));
  const NoiseModel declared = robot.noise();
  robot.set_noise(declared.Scaled(2));
  EXPECT_EQ(robot.noise().initial_position_std, 2 * declared.initial_position_std);
  EXPECT_EQ(robot.noise().acceleration_psd, 4 * declared.acceleration_psd);
  NoiseModel bad = declared;
  bad.acceleration_psd[2] = -1;
  try {
    robot.set_noise(bad);
    FAIL() << "accepted a negative acceleration_psd";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("Robot::set_noise: noise field acceleration_psd[2]"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(robot.noise().acceleration_psd, 4 * declared.acceleration_psd);  // unchanged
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

// 64-bit FNV-1a, written here from its definition, checked against published test vectors
uint64_t ReferenceFnv1a(const void* data, size_t size) {
  uint64_t hash = 14695981039346656037ull;
  for (size_t i = 0; i < size; ++i) {
    hash ^= static_cast<const unsigned char*>(data)[i];
    hash *= 1099511628211ull;
  }
  return hash;
}

TEST(Robot, ModelHashIsTheFnv1aOfTheCompiledModel) {
  auto of = [](const std::string& s) { return ReferenceFnv1a(s.data(), s.size()); };
  EXPECT_EQ(of(""), 0xcbf29ce484222325ull);
  EXPECT_EQ(of("a"), 0xaf63dc4c8601ec8cull);
  EXPECT_EQ(of("foobar"), 0x85944171f73967e8ull);
  TempFile file(ProbeArmXml("type='sphere' size='0.05'", ""));
  const Robot robot = Robot::Load(file.path());
  std::vector<unsigned char> bytes(mj_sizeModel(robot.model()));
  mj_saveModel(robot.model(), nullptr, bytes.data(), static_cast<int>(bytes.size()));
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(ReferenceFnv1a(bytes.data(), bytes.size())));
  EXPECT_EQ(robot.model_hash(), hex);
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

// the probe arm beside a box `pole` (and a nested box `cap` on it) with the given <custom> entries
std::string ObstacleScene(const std::string& custom) {
  std::string xml = ProbeArmXml("type='sphere' size='0.05'", R"(
    <body name="pole" pos="0.5 0 0">
      <geom name="pole_geom" type="box" size="0.02 0.02 0.3"/>
      <body name="cap" pos="0 0 0.3"><geom type="sphere" size="0.03"/></body>
    </body>
    <body name="cart" pos="0 0.5 0">
      <freejoint/><geom type="box" size="0.05 0.05 0.05"/>
    </body>
)", custom);
  // the cart's free joint comes first in qpos
  const std::string key = "qpos=\"0 0 0 0 0 0 0\"";
  xml.replace(xml.find(key), key.size(), "qpos=\"0 0.5 0 1 0 0 0  0 0 0 0 0 0 0\"");
  return xml;
}

TEST(Robot, SceneWithoutUncertainObstacleDeclaresNone) {
  TempFile file(ObstacleScene(""));
  EXPECT_TRUE(Robot::Load(file.path()).uncertain_obstacles().empty());
}

TEST(Robot, ReadsUncertainObstacles) {
  TempFile file(ObstacleScene(R"(
    <numeric name="pchekov:obstacle:pole:position_std" data="0.01"/>
    <numeric name="pchekov:obstacle:cap:position_std" data="0.01 0.02 0.03"/>
    <numeric name="pchekov:obstacle:cap:yaw_std" data="0.1"/>
)"));
  const Robot robot = Robot::Load(file.path());
  const auto& o = robot.uncertain_obstacles();
  ASSERT_EQ(o.size(), 2u);
  EXPECT_EQ(o[0].name, "pole");
  EXPECT_EQ(o[0].body, mj_name2id(robot.model(), mjOBJ_BODY, "pole"));
  EXPECT_EQ(o[0].position_std, Eigen::Vector3d::Constant(0.01));
  EXPECT_EQ(o[0].yaw_std, 0);
  EXPECT_EQ(o[1].name, "cap");
  EXPECT_EQ(o[1].position_std, Eigen::Vector3d(0.01, 0.02, 0.03));
  EXPECT_EQ(o[1].yaw_std, 0.1);
}

TEST(Robot, YawAloneDeclaresAnUncertainObstacle) {
  TempFile file(ObstacleScene(R"(<numeric name="pchekov:obstacle:pole:yaw_std" data="0.2"/>)"));
  const Robot robot = Robot::Load(file.path());
  ASSERT_EQ(robot.uncertain_obstacles().size(), 1u);
  EXPECT_EQ(robot.uncertain_obstacles()[0].position_std, Eigen::Vector3d::Zero());
  EXPECT_EQ(robot.uncertain_obstacles()[0].yaw_std, 0.2);
}

// each bad declaration: one line that names the entry and says what is wrong
TEST(Robot, BadUncertainObstacleNamesTheEntry) {
  const std::string p = "pchekov:obstacle:pole:position_std", y = "pchekov:obstacle:pole:yaw_std";
  const struct {
    std::string custom, entry, says;
  } cases[] = {
      {"<numeric name='" + p + "' data='-0.01'/>", p, "finite and >= 0"},
      {"<numeric name='" + p + "' data='0.01 nan 0'/>", p, "finite and >= 0"},
      {"<numeric name='" + p + "' data='inf'/>", p, "finite and >= 0"},
      {"<numeric name='" + p + "' data='0.01 0.01'/>", p, "has 2 values"},
      {"<numeric name='" + y + "' data='-1'/>", y, "finite and >= 0"},
      {"<numeric name='" + y + "' data='0.1 0.1'/>", y, "has 2 values"},
      {"<numeric name='pchekov:obstacle:nothing:position_std' data='0.01'/>",
       "pchekov:obstacle:nothing:position_std", "no body 'nothing'"},
      {"<numeric name='pchekov:obstacle:l3:position_std' data='0.01'/>",
       "pchekov:obstacle:l3:position_std", "part of the robot"},
      {"<numeric name='pchekov:obstacle:world:yaw_std' data='0.01'/>",
       "pchekov:obstacle:world:yaw_std", "part of the robot"},
      {"<numeric name='pchekov:obstacle:cart:position_std' data='0.01'/>",
       "pchekov:obstacle:cart:position_std", "has joints"},
      {"<numeric name='pchekov:obstacle:pole:positon_std' data='0.01'/>",
       "pchekov:obstacle:pole:positon_std", "position_std"},
      {"<text name='pchekov:obstacle:pole:position_std' data='0.01'/>", p, "<numeric"},
  };
  for (const auto& c : cases) {
    const std::string message = LoadError(ObstacleScene(c.custom));
    EXPECT_NE(message.find(c.entry), std::string::npos) << c.custom << ": " << message;
    EXPECT_NE(message.find(c.says), std::string::npos) << c.custom << ": " << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  }
}

// the base of the robot (a body the arm hangs from) and another declared arm are the robot's too
TEST(Robot, UncertainObstacleOnTheRobotsBaseOrOtherArmIsRefused) {
  std::string xml = ProbeArmXml("type='sphere' size='0.05'", R"(
    <body name="base" pos="0 0 -0.5"><geom type="box" size="0.1 0.1 0.1"/>
      <body name="other" pos="0.3 0 0">
        <joint name="other_j" axis="0 0 1" range="-1 1"/>
        <geom type="sphere" size="0.02"/><site name="other_tip"/>
      </body>
    </body>
)", R"(
    <text name="pchekov:arm:other:joints" data="other_j"/>
    <text name="pchekov:arm:other:end_effector" data="other_tip"/>
    <numeric name="pchekov:arm:other:velocity_limits" data="1"/>
    <text name="pchekov:planning_arm" data="right"/>
    <numeric name="pchekov:obstacle:base:position_std" data="0.01"/>
)");
  xml.replace(xml.find("qpos=\"0 0 0 0 0 0 0\""), 20, "qpos=\"0 0 0 0 0 0 0 0\"");
  const std::string message = LoadError(xml);
  EXPECT_NE(message.find("pchekov:obstacle:base:position_std"), std::string::npos) << message;
  EXPECT_NE(message.find("part of the robot"), std::string::npos) << message;
}

}  // namespace
}  // namespace pchekov
