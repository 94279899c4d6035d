// The KUKA iiwa 14 model and its shelf scene, checked with MuJoCo's C API against an independent
// reading of the transcribed Drake URDF (tests/data/iiwa14/iiwa14_kinematics.urdf, urdfdom):
// loading without warnings, forward kinematics, joint and actuator limits, inertials, contact-free
// home and zero configurations, and the pchekov <custom> declaration.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>
#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.h"

namespace pchekov {
namespace {

using test::SourcePath;

const char kScene[] = "scenes/iiwa_shelf.xml";
const char kRobot[] = "models/iiwa14/iiwa14.xml";
const char kUrdf[] = "tests/data/iiwa14/iiwa14_kinematics.urdf";
const char* const kLinks[] = {"iiwa_link_0", "iiwa_link_1", "iiwa_link_2", "iiwa_link_3",
                              "iiwa_link_4", "iiwa_link_5", "iiwa_link_6", "iiwa_link_7"};
constexpr int kDof = 7;

std::string JointName(int i) { return "iiwa_joint_" + std::to_string(i + 1); }

// Collects MuJoCo's warnings while alive (restoring the previous handler afterwards).
class WarningCapture {
 public:
  WarningCapture() : previous_(mju_user_warning) {
    text().clear();
    mju_user_warning = [](const char* msg) { text() += std::string(msg) + "\n"; };
  }
  ~WarningCapture() { mju_user_warning = previous_; }
  static std::string& text() {
    static std::string warnings;
    return warnings;
  }

 private:
  void (*previous_)(const char*);
};

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

// Loads `relative` (from the repository root); `error` gets the load error buffer.
ModelPtr Load(const std::string& relative, std::string* error = nullptr) {
  char buffer[1000] = "";
  ModelPtr m(mj_loadXML(SourcePath(relative).c_str(), nullptr, buffer, sizeof(buffer)));
  if (error) *error = buffer;
  return m;
}

// resets `d` to keyframe `home` and returns its index (-1 when missing: `d` is left alone)
int HomeKey(const mjModel* m, mjData* d) {
  const int key = mj_name2id(m, mjOBJ_KEY, "home");
  if (key >= 0) mj_resetDataKeyframe(m, d, key);
  return key;
}

urdf::ModelInterfaceSharedPtr LoadUrdf() { return urdf::parseURDFFile(SourcePath(kUrdf)); }

// ---- rigid transforms from the URDF, computed with urdfdom's own types (no MuJoCo kinematics)

urdf::Pose Compose(const urdf::Pose& a, const urdf::Pose& b) {
  urdf::Pose c;
  const urdf::Vector3 p = a.rotation * b.position;
  c.position = urdf::Vector3(a.position.x + p.x, a.position.y + p.y, a.position.z + p.z);
  c.rotation = a.rotation * b.rotation;
  return c;
}

urdf::Rotation AxisAngle(const urdf::Vector3& axis, double angle) {
  const double n = std::sqrt(axis.x * axis.x + axis.y * axis.y + axis.z * axis.z);
  const double s = std::sin(angle / 2) / n;
  urdf::Rotation r;
  r.setFromQuaternion(axis.x * s, axis.y * s, axis.z * s, std::cos(angle / 2));
  return r;
}

// world pose of every URDF link at joint angles `q` (by joint name; absent joints at 0), the
// URDF root at the world origin
std::map<std::string, urdf::Pose> UrdfLinkPoses(const urdf::ModelInterface& model,
                                                const std::map<std::string, double>& q) {
  std::map<std::string, urdf::Pose> poses;
  std::function<void(const urdf::Link&, const urdf::Pose&)> visit =
      [&](const urdf::Link& link, const urdf::Pose& X_WL) {
        poses[link.name] = X_WL;
        for (const auto& child : link.child_links) {
          const urdf::Joint& joint = *child->parent_joint;
          urdf::Pose X_LC = joint.parent_to_joint_origin_transform;
          if (joint.type == urdf::Joint::REVOLUTE || joint.type == urdf::Joint::CONTINUOUS) {
            const auto it = q.find(joint.name);
            urdf::Pose turn;
            turn.rotation = AxisAngle(joint.axis, it == q.end() ? 0.0 : it->second);
            X_LC = Compose(X_LC, turn);
          }
          visit(*child, Compose(X_WL, X_LC));
        }
      };
  visit(*model.getRoot(), urdf::Pose());
  return poses;
}

// rotation angle between a MuJoCo quaternion (w x y z) and a urdfdom rotation
double AngleBetween(const mjtNum* quat, const urdf::Rotation& r) {
  // relative rotation conj(q_mj) * q_urdf
  const double w1 = quat[0], x1 = -quat[1], y1 = -quat[2], z1 = -quat[3];
  const double w2 = r.w, x2 = r.x, y2 = r.y, z2 = r.z;
  const double w = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2;
  const double x = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2;
  const double y = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2;
  const double z = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2;
  return 2 * std::atan2(std::sqrt(x * x + y * y + z * z), std::abs(w));
}

double Distance(const mjtNum* p, const urdf::Vector3& v) {
  return std::sqrt((p[0] - v.x) * (p[0] - v.x) + (p[1] - v.y) * (p[1] - v.y) +
                   (p[2] - v.z) * (p[2] - v.z));
}

// 3x3 row-major rotation matrix of a urdfdom rotation
std::array<double, 9> Matrix(const urdf::Rotation& r) {
  std::array<double, 9> R;
  for (int c = 0; c < 3; ++c) {
    const urdf::Vector3 e(c == 0, c == 1, c == 2);
    const urdf::Vector3 col = r * e;
    R[c] = col.x;
    R[3 + c] = col.y;
    R[6 + c] = col.z;
  }
  return R;
}

// ---- the pchekov <custom> entries

bool Text(const mjModel* m, const char* name, std::string* data) {
  const int id = mj_name2id(m, mjOBJ_TEXT, name);
  if (id < 0) return false;
  *data = std::string(m->text_data + m->text_adr[id]);
  return true;
}

bool Numeric(const mjModel* m, const char* name, std::vector<double>* data) {
  const int id = mj_name2id(m, mjOBJ_NUMERIC, name);
  if (id < 0) return false;
  data->assign(m->numeric_data + m->numeric_adr[id],
               m->numeric_data + m->numeric_adr[id] + m->numeric_size[id]);
  return true;
}

std::vector<std::string> Words(const std::string& text) {
  std::istringstream in(text);
  std::vector<std::string> words;
  for (std::string w; in >> w;) words.push_back(w);
  return words;
}

TEST(Iiwa14Model, SceneAndRobotLoadWithoutWarnings) {
  for (const char* file : {kScene, kRobot}) {
    WarningCapture capture;
    std::string error;
    const ModelPtr m = Load(file, &error);
    ASSERT_TRUE(m) << file << ": " << error;
    EXPECT_EQ(error, "") << file;
    // a step from home also stays silent (contact and constraint buffers large enough)
    DataPtr d(mj_makeData(m.get()));
    HomeKey(m.get(), d.get());
    mj_forward(m.get(), d.get());
    mj_step(m.get(), d.get());
    EXPECT_EQ(WarningCapture::text(), "") << file;
    for (int w = 0; w < mjNWARNING; ++w) EXPECT_EQ(d->warning[w].number, 0) << file << " warning " << w;
  }
}

TEST(Iiwa14Model, ForwardKinematicsMatchesUrdf) {
  const urdf::ModelInterfaceSharedPtr urdf = LoadUrdf();
  ASSERT_TRUE(urdf) << "urdfdom cannot parse " << SourcePath(kUrdf);
  const ModelPtr m = Load(kScene);
  ASSERT_TRUE(m);
  DataPtr d(mj_makeData(m.get()));
  const int ee = mj_name2id(m.get(), mjOBJ_SITE, "iiwa_link_ee_kuka");
  const int tool0 = mj_name2id(m.get(), mjOBJ_SITE, "iiwa_link_ee");
  const int link7 = mj_name2id(m.get(), mjOBJ_BODY, "iiwa_link_7");
  ASSERT_GE(ee, 0);
  ASSERT_GE(tool0, 0);
  ASSERT_GE(link7, 0);

  std::mt19937_64 rng(20190520);
  double worst_position = 0, worst_angle = 0, worst_flange = 0;
  for (int k = 0; k < 200; ++k) {
    std::map<std::string, double> q;
    for (int i = 0; i < kDof; ++i) {
      const std::string name = JointName(i);
      const int id = mj_name2id(m.get(), mjOBJ_JOINT, name.c_str());
      ASSERT_GE(id, 0) << name;
      const double v = std::uniform_real_distribution<double>(m->jnt_range[2 * id],
                                                             m->jnt_range[2 * id + 1])(rng);
      q[name] = v;
      d->qpos[m->jnt_qposadr[id]] = v;
    }
    mj_kinematics(m.get(), d.get());
    const auto poses = UrdfLinkPoses(*urdf, q);
    // every link body, and the two flange frames (sites)
    for (const char* link : kLinks) {
      const int b = mj_name2id(m.get(), mjOBJ_BODY, link);
      ASSERT_GE(b, 0) << link;
      ASSERT_TRUE(poses.count(link)) << link;
      const urdf::Pose& X = poses.at(link);
      worst_position = std::max(worst_position, Distance(d->xpos + 3 * b, X.position));
      worst_angle = std::max(worst_angle, AngleBetween(d->xquat + 4 * b, X.rotation));
    }
    for (const int site : {ee, tool0}) {
      const urdf::Pose& X = poses.at(mj_id2name(m.get(), mjOBJ_SITE, site));
      mjtNum quat[4];
      mju_mat2Quat(quat, d->site_xmat + 9 * site);
      worst_position = std::max(worst_position, Distance(d->site_xpos + 3 * site, X.position));
      worst_angle = std::max(worst_angle, AngleBetween(quat, X.rotation));
    }
    // the end effector: 0.045 m along link 7's z axis from the joint 7 frame, same orientation
    for (int r = 0; r < 3; ++r) {
      const double expected = d->xpos[3 * link7 + r] + 0.045 * d->xmat[9 * link7 + 3 * r + 2];
      worst_flange = std::max(worst_flange, std::abs(d->site_xpos[3 * ee + r] - expected));
    }
    for (int e = 0; e < 9; ++e) {
      worst_flange = std::max(worst_flange,
                              std::abs(d->site_xmat[9 * ee + e] - d->xmat[9 * link7 + e]));
    }
  }
  std::printf("iiwa14 FK vs URDF over 200 configurations: position %.3g m, angle %.3g rad, "
              "flange offset %.3g\n", worst_position, worst_angle, worst_flange);
  EXPECT_LT(worst_position, 1e-6);
  EXPECT_LT(worst_angle, 1e-6);
  EXPECT_LT(worst_flange, 1e-9);
}

TEST(Iiwa14Model, JointsActuatorsAndInertialsMatchUrdf) {
  const urdf::ModelInterfaceSharedPtr urdf = LoadUrdf();
  ASSERT_TRUE(urdf);
  const ModelPtr m = Load(kScene);
  ASSERT_TRUE(m);
  ASSERT_EQ(m->nq, kDof);
  ASSERT_EQ(m->nu, kDof);
  for (int i = 0; i < kDof; ++i) {
    const std::string name = JointName(i);
    const urdf::JointConstSharedPtr joint = urdf->getJoint(name);
    ASSERT_TRUE(joint && joint->limits && joint->dynamics) << name;
    const int j = mj_name2id(m.get(), mjOBJ_JOINT, name.c_str());
    ASSERT_GE(j, 0) << name;
    EXPECT_EQ(m->jnt_type[j], mjJNT_HINGE) << name;
    EXPECT_EQ(m->jnt_qposadr[j], i) << name;
    EXPECT_TRUE(m->jnt_limited[j]) << name;
    EXPECT_DOUBLE_EQ(m->jnt_range[2 * j], joint->limits->lower) << name;
    EXPECT_DOUBLE_EQ(m->jnt_range[2 * j + 1], joint->limits->upper) << name;
    EXPECT_DOUBLE_EQ(m->dof_damping[m->jnt_dofadr[j]], joint->dynamics->damping) << name;
    // the joint turns its URDF child link
    EXPECT_STREQ(mj_id2name(m.get(), mjOBJ_BODY, m->jnt_bodyid[j]),
                 joint->child_link_name.c_str());
    // one torque motor, gear 1, ctrlrange = +-effort
    int motors = 0;
    for (int u = 0; u < m->nu; ++u) {
      if (m->actuator_trntype[u] != mjTRN_JOINT || m->actuator_trnid[2 * u] != j) continue;
      ++motors;
      EXPECT_EQ(m->actuator_gaintype[u], mjGAIN_FIXED) << name;
      EXPECT_EQ(m->actuator_biastype[u], mjBIAS_NONE) << name;
      EXPECT_EQ(m->actuator_dyntype[u], mjDYN_NONE) << name;
      EXPECT_DOUBLE_EQ(m->actuator_gainprm[mjNGAIN * u], 1) << name;
      EXPECT_DOUBLE_EQ(m->actuator_gear[6 * u], 1) << name;
      EXPECT_TRUE(m->actuator_ctrllimited[u]) << name;
      EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * u], -joint->limits->effort) << name;
      EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * u + 1], joint->limits->effort) << name;
    }
    EXPECT_EQ(motors, 1) << name;
  }
  // inertials: mass, centre of mass and the full inertia tensor in the link frame
  for (const char* link : kLinks) {
    const urdf::LinkConstSharedPtr l = urdf->getLink(link);
    ASSERT_TRUE(l && l->inertial) << link;
    const urdf::Inertial& in = *l->inertial;
    const int b = mj_name2id(m.get(), mjOBJ_BODY, link);
    ASSERT_GE(b, 0) << link;
    EXPECT_NEAR(m->body_mass[b], in.mass, 1e-12) << link;
    EXPECT_NEAR(Distance(m->body_ipos + 3 * b, in.origin.position), 0, 1e-12) << link;
    // URDF: I_link = R I_inertial R^T; MuJoCo: I_link = Q diag(body_inertia) Q^T
    const std::array<double, 9> R = Matrix(in.origin.rotation);
    const double I_in[9] = {in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz};
    mjtNum Q[9];
    mju_quat2Mat(Q, m->body_iquat + 4 * b);
    double worst = 0;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        double urdf_rc = 0, mj_rc = 0;
        for (int k = 0; k < 3; ++k) {
          mj_rc += Q[3 * r + k] * m->body_inertia[3 * b + k] * Q[3 * c + k];
          for (int l2 = 0; l2 < 3; ++l2) urdf_rc += R[3 * r + k] * I_in[3 * k + l2] * R[3 * c + l2];
        }
        worst = std::max(worst, std::abs(urdf_rc - mj_rc));
      }
    }
    EXPECT_LT(worst, 1e-12) << link;
  }
}

TEST(Iiwa14Model, HomeAndZeroConfigurationsAreContactFree) {
  const ModelPtr m = Load(kScene);
  ASSERT_TRUE(m);
  DataPtr d(mj_makeData(m.get()));
  const int key = HomeKey(m.get(), d.get());
  ASSERT_GE(key, 0);
  mj_kinematics(m.get(), d.get());
  mj_collision(m.get(), d.get());
  EXPECT_EQ(d->ncon, 0) << "home";
  mj_resetData(m.get(), d.get());
  mj_kinematics(m.get(), d.get());
  mj_collision(m.get(), d.get());
  EXPECT_EQ(d->ncon, 0) << "zero configuration";
  // the robot file alone too
  const ModelPtr robot = Load(kRobot);
  ASSERT_TRUE(robot);
  DataPtr rd(mj_makeData(robot.get()));
  mj_kinematics(robot.get(), rd.get());
  mj_collision(robot.get(), rd.get());
  EXPECT_EQ(rd->ncon, 0) << kRobot << " at the zero configuration";
}

TEST(Iiwa14Model, HomeControlsAreGravityTorques) {
  const ModelPtr m = Load(kScene);
  ASSERT_TRUE(m);
  DataPtr d(mj_makeData(m.get()));
  const int key = HomeKey(m.get(), d.get());
  ASSERT_GE(key, 0);
  mj_forward(m.get(), d.get());
  for (int i = 0; i < kDof; ++i) {
    EXPECT_NEAR(m->key_ctrl[key * m->nu + i], d->qfrc_bias[i], 1e-3) << JointName(i);
  }
}

TEST(Iiwa14Model, DeclaresTheArmAndTheQueries) {
  const urdf::ModelInterfaceSharedPtr urdf = LoadUrdf();
  ASSERT_TRUE(urdf);
  const ModelPtr m = Load(kScene);
  ASSERT_TRUE(m);
  std::string text;
  ASSERT_TRUE(Text(m.get(), "pchekov:arm:iiwa:joints", &text));
  const std::vector<std::string> joints = Words(text);
  ASSERT_EQ(joints.size(), 7u);
  for (int i = 0; i < kDof; ++i) {
    EXPECT_EQ(joints[i], JointName(i));
    EXPECT_GE(mj_name2id(m.get(), mjOBJ_JOINT, joints[i].c_str()), 0) << joints[i];
  }
  ASSERT_TRUE(Text(m.get(), "pchekov:arm:iiwa:end_effector", &text));
  EXPECT_EQ(text, "iiwa_link_ee_kuka");
  EXPECT_GE(mj_name2id(m.get(), mjOBJ_SITE, text.c_str()), 0);

  std::vector<double> values;
  ASSERT_TRUE(Numeric(m.get(), "pchekov:arm:iiwa:approach_axis", &values));
  EXPECT_EQ(values, (std::vector<double>{0, 0, 1}));
  ASSERT_TRUE(Numeric(m.get(), "pchekov:arm:iiwa:velocity_limits", &values));
  ASSERT_EQ(values.size(), 7u);
  for (int i = 0; i < kDof; ++i) {
    const urdf::JointConstSharedPtr joint = urdf->getJoint(JointName(i));
    ASSERT_TRUE(joint && joint->limits);
    EXPECT_NEAR(values[i], joint->limits->velocity, 1e-12) << JointName(i);
  }

  // scene entries
  ASSERT_TRUE(Text(m.get(), "pchekov:title", &text));
  EXPECT_EQ(text, "KUKA iiwa 14 at a shelf");
  for (const char* region : {"pchekov:queries:start_region", "pchekov:queries:goal_region"}) {
    ASSERT_TRUE(Numeric(m.get(), region, &values)) << region;
    ASSERT_EQ(values.size(), 6u) << region;
    for (int k = 0; k < 3; ++k) EXPECT_LT(values[k], values[3 + k]) << region;
  }
  ASSERT_TRUE(Numeric(m.get(), "pchekov:queries:approach_direction", &values));
  EXPECT_EQ(values, (std::vector<double>{1, 0, 0}));
  ASSERT_TRUE(Numeric(m.get(), "pchekov:queries:max_tilt", &values));
  ASSERT_EQ(values.size(), 1u);
  EXPECT_GT(values[0], 0);
  EXPECT_LT(values[0], M_PI / 2);
  ASSERT_TRUE(Text(m.get(), "pchekov:queries:either_way", &text));
  EXPECT_EQ(text, "true");
}

}  // namespace
}  // namespace pchekov
