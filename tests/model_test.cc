// The Baxter model and scenes: kinematics against the URDF, loading, contacts, holding still.
#include <gtest/gtest.h>
#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>

#include <Eigen/Geometry>
#include <fstream>
#include <map>
#include <random>

#include "pchekov/collision.h"
#include "pchekov/robot.h"
#include "test_util.h"

namespace pchekov {
namespace {

using test::SourcePath;

const char* const kScenes[] = {"scenes/tabletop_pole.xml", "scenes/tabletop_container.xml"};

// the arms' kinematic chains and joint limits transcribed from Rethink Robotics' baxter.urdf
// (tests/data/baxter/SOURCE.md): the independent reference the MJCF is checked against
const char kBaxterUrdf[] = "tests/data/baxter/baxter_kinematics.urdf";

Eigen::Isometry3d ToEigen(const urdf::Pose& pose) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() << pose.position.x, pose.position.y, pose.position.z;
  X.linear() = Eigen::Quaterniond(pose.rotation.w, pose.rotation.x, pose.rotation.y,
                                  pose.rotation.z).toRotationMatrix();
  return X;
}

// world pose of every URDF link at joint angles `q` (by joint name; absent joints at 0),
// computed with Eigen from the URDF's joint origins and axes
std::map<std::string, Eigen::Isometry3d> UrdfLinkPoses(const urdf::ModelInterface& model,
                                                       const std::map<std::string, double>& q) {
  std::map<std::string, Eigen::Isometry3d> poses;
  std::function<void(const urdf::Link&, const Eigen::Isometry3d&)> visit =
      [&](const urdf::Link& link, const Eigen::Isometry3d& X_WL) {
        poses[link.name] = X_WL;
        for (const auto& child : link.child_links) {
          const urdf::Joint& joint = *child->parent_joint;
          Eigen::Isometry3d X_LC = ToEigen(joint.parent_to_joint_origin_transform);
          if (joint.type == urdf::Joint::REVOLUTE || joint.type == urdf::Joint::CONTINUOUS) {
            const auto it = q.find(joint.name);
            const double angle = it == q.end() ? 0.0 : it->second;
            const Eigen::Vector3d axis(joint.axis.x, joint.axis.y, joint.axis.z);
            X_LC.rotate(Eigen::AngleAxisd(angle, axis.normalized()));
          }
          visit(*child, X_WL * X_LC);
        }
      };
  visit(*model.getRoot(), Eigen::Isometry3d::Identity());
  return poses;
}

TEST(BaxterModel, ForwardKinematicsMatchesUrdf) {
  const std::string urdf_path = SourcePath(kBaxterUrdf);
  ASSERT_TRUE(std::ifstream(urdf_path).good()) << "no URDF at " << urdf_path;
  const urdf::ModelInterfaceSharedPtr urdf = urdf::parseURDFFile(urdf_path);
  ASSERT_TRUE(urdf) << "urdfdom cannot parse " << urdf_path;

  const Robot robot = Robot::Load(SourcePath(kScenes[0]));
  const mjModel* m = robot.model();
  DataPtr d = robot.MakeData();
  const char* links[] = {"upper_shoulder", "lower_shoulder", "upper_elbow", "lower_elbow",
                         "upper_forearm",  "lower_forearm",  "wrist",       "hand"};
  const char* joints[] = {"s0", "s1", "e0", "e1", "w0", "w1", "w2"};
  std::mt19937_64 rng(2019);
  double worst_position = 0, worst_angle = 0;
  for (int k = 0; k < 200; ++k) {
    std::map<std::string, double> q;
    for (const char* side : {"right", "left"}) {
      for (const char* j : joints) {
        const std::string name = std::string(side) + "_" + j;
        const int id = mj_name2id(m, mjOBJ_JOINT, name.c_str());
        ASSERT_GE(id, 0) << name;
        const double v = std::uniform_real_distribution<double>(m->jnt_range[2 * id],
                                                               m->jnt_range[2 * id + 1])(rng);
        q[name] = v;
        d->qpos[m->jnt_qposadr[id]] = v;
      }
    }
    mj_kinematics(m, d.get());
    const auto poses = UrdfLinkPoses(*urdf, q);
    for (const char* side : {"right", "left"}) {
      for (const char* link : links) {
        const std::string name = std::string(side) + "_" + link;
        const int body = mj_name2id(m, mjOBJ_BODY, name.c_str());
        ASSERT_GE(body, 0) << "no body " << name;
        ASSERT_TRUE(poses.count(name)) << "no URDF link " << name;
        const Eigen::Isometry3d& X = poses.at(name);
        const Eigen::Vector3d p(d->xpos[3 * body], d->xpos[3 * body + 1], d->xpos[3 * body + 2]);
        const mjtNum* wq = d->xquat + 4 * body;
        const Eigen::Quaterniond quat(wq[0], wq[1], wq[2], wq[3]);
        worst_position = std::max(worst_position, (p - X.translation()).norm());
        worst_angle = std::max(worst_angle,
                               Eigen::AngleAxisd(quat.toRotationMatrix() * X.linear().transpose()).angle());
      }
    }
    // the end-effector site sits at the URDF's gripper endpoint
    const Eigen::Vector3d ee(d->site_xpos[3 * robot.end_effector_site()],
                             d->site_xpos[3 * robot.end_effector_site() + 1],
                             d->site_xpos[3 * robot.end_effector_site() + 2]);
    worst_position = std::max(worst_position, (ee - poses.at("right_gripper").translation()).norm());
  }
  EXPECT_LT(worst_position, 1e-6);
  EXPECT_LT(worst_angle, 1e-6);
}

TEST(BaxterModel, JointLimitsMatchUrdf) {
  const std::string urdf_path = SourcePath(kBaxterUrdf);
  ASSERT_TRUE(std::ifstream(urdf_path).good()) << "no URDF at " << urdf_path;
  const urdf::ModelInterfaceSharedPtr urdf = urdf::parseURDFFile(urdf_path);
  ASSERT_TRUE(urdf) << "urdfdom cannot parse " << urdf_path;
  const Robot robot = Robot::Load(SourcePath(kScenes[0]));
  for (int i = 0; i < robot.dof(); ++i) {
    const auto joint = urdf->getJoint(robot.joint_names()[i]);
    ASSERT_TRUE(joint && joint->limits) << robot.joint_names()[i];
    EXPECT_NEAR(robot.lower_limits()[i], joint->limits->lower, 1e-9) << robot.joint_names()[i];
    EXPECT_NEAR(robot.upper_limits()[i], joint->limits->upper, 1e-9) << robot.joint_names()[i];
    EXPECT_NEAR(robot.velocity_limits()[i], joint->limits->velocity, 1e-9) << robot.joint_names()[i];
    const int act = mj_name2id(robot.model(), mjOBJ_ACTUATOR, robot.joint_names()[i].c_str());
    ASSERT_GE(act, 0) << "no actuator " << robot.joint_names()[i];
    EXPECT_NEAR(robot.model()->actuator_ctrlrange[2 * act + 1], joint->limits->effort, 1e-9);
    EXPECT_NEAR(robot.model()->actuator_ctrlrange[2 * act], -joint->limits->effort, 1e-9);
  }
}

class Scene : public ::testing::TestWithParam<const char*> {};

TEST_P(Scene, LoadsWithoutWarningsAndHomeIsFree) {
  const Robot robot = Robot::Load(SourcePath(GetParam()));
  DataPtr d = robot.MakeData();
  mj_forward(robot.model(), d.get());
  for (int w = 0; w < mjNWARNING; ++w) EXPECT_EQ(d->warning[w].number, 0) << "warning " << w;
  const CollisionChecker checker(robot);
  EXPECT_FALSE(checker.InCollision(robot.HomeArm()));
  EXPECT_TRUE(checker.CollidingPairs(robot.HomeArm()).empty());
  // the home keyframe is free of every contact, not only the planning arm's
  EXPECT_EQ(d->ncon, 0);
}

TEST_P(Scene, MarginDistanceSignAgreesWithIndicator) {
  const Robot robot = Robot::Load(SourcePath(GetParam()));
  const CollisionChecker checker(robot);
  std::mt19937_64 rng(99);
  int colliding = 0;
  const int n = 10000;
  for (int k = 0; k < n; ++k) {
    Eigen::VectorXd q(robot.dof());
    for (int i = 0; i < robot.dof(); ++i) {
      q[i] = std::uniform_real_distribution<double>(robot.lower_limits()[i],
                                                    robot.upper_limits()[i])(rng);
    }
    const bool c = checker.InCollision(q);
    const double distance = checker.MinDistance(q, 0.05);
    ASSERT_EQ(c, distance < 0) << "k=" << k << " distance " << distance;
    colliding += c;
  }
  // random configurations hit and miss: the check is not vacuous
  EXPECT_GT(colliding, n / 20);
  EXPECT_LT(colliding, n - n / 20);
}

TEST_P(Scene, HoldsStillAtHomeWithGravityCompensation) {
  const Robot robot = Robot::Load(SourcePath(GetParam()));
  const mjModel* m = robot.model();
  DataPtr d = robot.MakeData();
  for (int step = 0; step < static_cast<int>(2.0 / m->opt.timestep); ++step) {
    mj_forward(m, d.get());
    // qfrc_bias at rest is the gravity torque; each motor drives one joint with gear 1
    for (int a = 0; a < m->nu; ++a) {
      const int dof = m->jnt_dofadr[m->actuator_trnid[2 * a]];
      d->ctrl[a] = d->qfrc_bias[dof] / m->actuator_gear[6 * a];
      ASSERT_LE(std::abs(d->ctrl[a]), m->actuator_ctrlrange[2 * a + 1]) << "actuator " << a;
    }
    mj_step(m, d.get());
  }
  const Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(d->qpos, m->nq);
  EXPECT_LT((q - robot.home_qpos()).cwiseAbs().maxCoeff(), 1e-3);
}

struct KnownConfiguration {
  const char* what;
  std::vector<double> q;           // right arm s0 s1 e0 e1 w0 w1 w2 (rad)
  const char* pole_hit;            // a geom the arm touches in the pole scene, or nullptr
  const char* container_hit;       // the same in the container scene
};

// found by hand and with a search over random configurations when the model was written
const std::vector<KnownConfiguration> kKnown = {
    {"zero", {0, 0, 0, 0, 0, 0, 0}, nullptr, nullptr},
    {"above the table", {0.2183, -0.8152, 0.0007, 1.5687, -0.0006, 0.8173, 0.0189}, nullptr, nullptr},
    {"gripper in the container", {0.6443, -0.4838, -0.0014, 1.4039, 0.0021, 0.6507, 0.43}, "pole", nullptr},
    {"through a container wall", {0.8851, -0.4899, -0.0107, 1.4201, 0.0158, 0.6407, 0.6438}, nullptr,
     "container_wall_yp"},
    {"forearm through the pole", {0.65, 0, 0, 0, 0, 0, 0}, "pole", nullptr},
    {"wrist in the table", {0.4308, 0.236, 0, 0.078, 0, 1.3152, 0.2076}, "table_top", "table_top"},
    {"folded against the torso", {-1.239, -0.797, -2.072, 1.935, -0.793, 1.062, 1.219}, "torso_box",
     "torso_box"},
    {"hand against its shoulder", {0, -1.2, 0, 2.6, 0, 2.0, 0}, "right_upper_shoulder_c0",
     "right_upper_shoulder_c0"},
    {"against the left arm", {0.811, 0.742, 1.403, 1.865, 2.365, -0.407, -2.096},
     "left_upper_shoulder_c0", "left_upper_shoulder_c0"},
};

TEST_P(Scene, KnownFreeAndCollidingConfigurations) {
  const Robot robot = Robot::Load(SourcePath(GetParam()));
  const CollisionChecker checker(robot);
  const bool pole = std::string(GetParam()).find("pole") != std::string::npos;
  for (const auto& known : kKnown) {
    const Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(known.q.data(), 7);
    const char* hit = pole ? known.pole_hit : known.container_hit;
    const auto pairs = checker.CollidingPairs(q);
    EXPECT_EQ(checker.InCollision(q), hit != nullptr) << known.what;
    if (!hit) continue;
    bool found = false;
    for (const auto& p : pairs) {
      EXPECT_EQ(p.first.rfind("right_", 0), 0u) << known.what << ": arm geom first";
      found |= p.second.rfind(hit, 0) == 0 || p.first.rfind(hit, 0) == 0;
    }
    EXPECT_TRUE(found) << known.what << ": no contact with " << hit;
  }
}

INSTANTIATE_TEST_SUITE_P(BothScenes, Scene, ::testing::ValuesIn(kScenes),
                         [](const auto& info) {
                           return std::string(info.param).find("pole") != std::string::npos
                                      ? "pole"
                                      : "container";
                         });

}  // namespace
}  // namespace pchekov
