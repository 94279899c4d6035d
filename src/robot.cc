#include "pchekov/robot.h"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>

#include "custom_entries.h"
#include "hash.h"
#include "pchekov/error.h"
#include "pchekov/mujoco_log.h"

namespace pchekov {
namespace {

// the compiled model in MuJoCo's binary format: covers included files and defaults
std::string HashModel(const mjModel* m) {
  std::vector<unsigned char> buffer(mj_sizeModel(m));
  mj_saveModel(m, nullptr, buffer.data(), static_cast<int>(buffer.size()));
  return internal::Hex16(internal::Fnv1a(buffer.data(), buffer.size()));
}

using internal::CustomNumeric;
using internal::CustomText;

std::string ArmEntry(const std::string& arm, const char* field) {
  return "pchekov:arm:" + arm + ":" + field;
}

std::string JoinWords(const std::vector<std::string>& words) {
  std::string joined;
  for (const std::string& w : words) joined += (joined.empty() ? "" : ", ") + w;
  return joined;
}

// the arm that plans: `requested`, else the scene's pchekov:planning_arm, else the only one
std::string ChooseArm(const mjModel* m, const std::string& where,
                      const std::vector<std::string>& arms, const std::string& requested) {
  if (arms.empty()) {
    throw Error(where + " declares no arm: add <text name=\"pchekov:arm:NAME:joints\" "
                "data=\"the planning joints in order\"/> and its other entries to <custom> "
                "(docs/scenes.md)");
  }
  std::string arm = requested;
  if (arm.empty()) {
    const auto declared = CustomText(m, "pchekov:planning_arm");
    if (declared) {
      arm = *declared;
    } else if (arms.size() == 1) {
      arm = arms[0];
    } else {
      throw Error(where + " declares the arms " + JoinWords(arms) +
                  ": pick one with --arm, or add <text name=\"pchekov:planning_arm\" data=\"" +
                  arms[0] + "\"/> to the scene's <custom>");
    }
  }
  if (std::find(arms.begin(), arms.end(), arm) == arms.end()) {
    throw Error(where + " declares no arm '" + arm + "' (arms: " + JoinWords(arms) + ")");
  }
  return arm;
}

// the name of the first actuator on joint j that is not a plain torque motor, or ""
std::string NonMotorActuator(const mjModel* m, int j) {
  for (int u = 0; u < m->nu; ++u) {
    const bool on_joint = (m->actuator_trntype[u] == mjTRN_JOINT ||
                           m->actuator_trntype[u] == mjTRN_JOINTINPARENT) &&
                          m->actuator_trnid[2 * u] == j;
    const bool motor = m->actuator_gaintype[u] == mjGAIN_FIXED &&
                       m->actuator_biastype[u] == mjBIAS_NONE &&
                       m->actuator_dyntype[u] == mjDYN_NONE;
    if (on_joint && !motor) {
      const char* name = mj_id2name(m, mjOBJ_ACTUATOR, u);
      return name ? std::string(name) : fmt::format("actuator {}", u);
    }
  }
  return "";
}

// a planning joint: exists, is a limited hinge, and no servo drives it
int PlanningJoint(const mjModel* m, const std::string& where, const std::string& entry,
                  const std::string& name) {
  const int j = mj_name2id(m, mjOBJ_JOINT, name.c_str());
  if (j < 0) throw Error(where + ", " + entry + ": no joint '" + name + "' in the scene");
  if (m->jnt_type[j] != mjJNT_HINGE) {
    throw Error(where + ", " + entry + ": joint '" + name +
                "' is not a hinge; list only hinge joints");
  }
  if (!m->jnt_limited[j]) {
    throw Error(where + ", " + entry + ": joint '" + name +
                "' has no range; give it range=\"lower upper\" (rad) and limited=\"true\"");
  }
  const std::string servo = NonMotorActuator(m, j);
  if (!servo.empty()) {
    throw Error(where + ", " + entry + ": joint '" + name + "' is driven by '" + servo +
                "', which is not a torque motor; drive planning joints with <motor joint=\"" +
                name + "\" ctrlrange=\"-effort effort\"/> (the executor applies torques)");
  }
  return j;
}

// the values of a numeric entry with 1 value (for every joint) or `size` values, each finite and
// >= 0; nothing when the entry is absent
std::optional<Eigen::VectorXd> NonNegativeEntry(const mjModel* m, const std::string& where,
                                                const std::string& entry, int size) {
  const auto data = CustomNumeric(m, entry);
  if (!data) return std::nullopt;
  const int n = static_cast<int>(data->size());
  if (n != 1 && n != size) {
    throw Error(
        fmt::format("{}, {}: has {} values; give {}", where, entry, n,
                    size == 1 ? "1" : fmt::format("1 or {} (one per planning joint)", size)));
  }
  Eigen::VectorXd v(size);
  for (int i = 0; i < size; ++i) {
    const double x = (*data)[n == 1 ? 0 : i];
    if (!std::isfinite(x) || x < 0) {
      throw Error(fmt::format("{}, {}: value {:g} must be finite and >= 0", where, entry, x));
    }
    v[i] = x;
  }
  return v;
}

// pchekov:noise:*, each entry falling back to NoiseModel::Default's value
NoiseModel DeclaredNoise(const mjModel* m, const std::string& where, int dof) {
  NoiseModel noise = NoiseModel::Default(dof);
  std::vector<std::string> missing;
  auto vector_field = [&](const char* field, Eigen::VectorXd& value) {
    if (const auto v = NonNegativeEntry(m, where, std::string("pchekov:noise:") + field, dof)) {
      value = *v;
    } else {
      missing.push_back(field);
    }
  };
  auto scalar_field = [&](const char* field, double& value) {
    if (const auto v = NonNegativeEntry(m, where, std::string("pchekov:noise:") + field, 1)) {
      value = (*v)[0];
    } else {
      missing.push_back(field);
    }
  };
  vector_field("initial_position_std", noise.initial_position_std);
  vector_field("initial_velocity_std", noise.initial_velocity_std);
  vector_field("acceleration_psd", noise.acceleration_psd);
  scalar_field("camera_position_std", noise.camera_position_std);
  scalar_field("camera_orientation_std", noise.camera_orientation_std);
  scalar_field("encoder_std", noise.encoder_std);
  if (!missing.empty()) {
    spdlog::warn("{} declares no pchekov:noise: {}; using the built-in values (docs/scenes.md; "
                 "tools/calibrate_noise.sh finds a scale for a new robot)",
                 where, JoinWords(missing));
  }
  try {
    noise.Validate(dof);
  } catch (const Error& e) {
    throw Error(where + ", pchekov:noise: " + e.what());
  }
  return noise;
}

// bodies of the robot: those any declared arm's joints move, and their ancestors (its base)
std::vector<bool> RobotBodies(const mjModel* m, const std::vector<std::string>& arms) {
  std::vector<bool> robot(m->nbody, false);
  for (const std::string& arm : arms) {
    for (const std::string& name : internal::Words(CustomText(m, ArmEntry(arm, "joints")).value())) {
      const int j = mj_name2id(m, mjOBJ_JOINT, name.c_str());
      if (j >= 0) robot[m->jnt_bodyid[j]] = true;
    }
  }
  for (int b = 1; b < m->nbody; ++b) {  // bodies come after their parents
    if (robot[m->body_parentid[b]]) robot[b] = true;
  }
  for (int b = m->nbody - 1; b > 0; --b) {
    if (robot[b]) {
      for (int a = m->body_parentid[b]; a > 0 && !robot[a]; a = m->body_parentid[a]) robot[a] = true;
    }
  }
  return robot;
}

// the body of a `pchekov:obstacle:BODY:*` entry: exists, is not the robot's, has no joint
int ObstacleBody(const mjModel* m, const std::string& where, const std::string& entry,
                 const std::string& name, const std::vector<bool>& robot) {
  const int b = mj_name2id(m, mjOBJ_BODY, name.c_str());
  if (b < 0) throw Error(where + ", " + entry + ": no body '" + name + "' in the scene");
  if (b == 0 || robot[b]) {
    throw Error(where + ", " + entry + ": body '" + name + "' is part of the robot" +
                (b == 0 ? " (the world)" : "") + "; declare uncertainty on obstacle bodies only");
  }
  if (m->body_jntnum[b] > 0) {
    throw Error(where + ", " + entry + ": body '" + name + "' has joints; declare uncertainty "
                "on a fixed obstacle body (no <joint>, no <freejoint>)");
  }
  return b;
}

}  // namespace

Robot Robot::Load(const std::string& scene_path, const std::string& arm) {
  // MuJoCo errors become pchekov::Error, warnings go to spdlog (instead of exit and stdout)
  InstallMujocoHandlers();
  if (!std::ifstream(scene_path).good()) {
    throw Error("Robot::Load: cannot read scene file '" + scene_path + "'");
  }
  char error[1024] = "";
  mjModel* raw = mj_loadXML(scene_path.c_str(), nullptr, error, sizeof(error));
  if (!raw) {
    // MuJoCo's message spans lines; keep the error to one
    std::string message = error;
    for (char& c : message) c = c == '\n' ? ' ' : c;
    while (!message.empty() && message.back() == ' ') message.pop_back();
    throw Error("Robot::Load: cannot load scene '" + scene_path + "': " + message);
  }
  if (error[0]) spdlog::warn("MuJoCo warning loading '{}': {}", scene_path, error);
  return Robot(ModelPtr(raw, mj_deleteModel), scene_path, arm);
}

Robot::Robot(ModelPtr model, std::string scene_path, const std::string& arm)
    : model_(std::move(model)), scene_path_(std::move(scene_path)) {
  const mjModel* m = model_.get();
  const std::string where = "Robot::Load: scene '" + scene_path_ + "'";
  declared_arms_ = internal::CustomTextsBetween(m, "pchekov:arm:", ":joints");
  arm_ = ChooseArm(m, where, declared_arms_, arm);
  title_ = CustomText(m, "pchekov:title").value_or(
      std::filesystem::path(scene_path_).stem().string());
  ReadJoints(where);
  ReadEndEffector(where);
  noise_ = DeclaredNoise(m, where, dof());
  ReadUncertainObstacles(where);
  const int key = mj_name2id(m, mjOBJ_KEY, "home");
  if (key < 0) {
    throw Error(where + " has no keyframe 'home'; add <keyframe><key name=\"home\" "
                "qpos=\"...\"/></keyframe>");
  }
  model_hash_ = HashModel(m);
  home_qpos_ = Eigen::Map<const Eigen::VectorXd>(m->key_qpos + key * m->nq, m->nq);
  spdlog::debug("loaded '{}': arm '{}' with {} joints, nq={} nv={} nu={} ngeom={}", scene_path_,
                arm_, dof(), m->nq, m->nv, m->nu, m->ngeom);
}

void Robot::ReadJoints(const std::string& where) {
  const mjModel* m = model_.get();
  const std::string entry = ArmEntry(arm_, "joints");
  joint_names_ = internal::Words(CustomText(m, entry).value());
  if (joint_names_.empty()) throw Error(where + ", " + entry + ": names no joint");
  const int n = dof();
  std::vector<int> joints;
  lower_.resize(n);
  upper_.resize(n);
  for (int i = 0; i < n; ++i) {
    const int j = PlanningJoint(m, where, entry, joint_names_[i]);
    if (std::find(joints.begin(), joints.end(), j) != joints.end()) {
      throw Error(where + ", " + entry + ": joint '" + joint_names_[i] + "' is listed twice");
    }
    joints.push_back(j);
    qpos_adr_.push_back(m->jnt_qposadr[j]);
    dof_adr_.push_back(m->jnt_dofadr[j]);
    lower_[i] = m->jnt_range[2 * j];
    upper_[i] = m->jnt_range[2 * j + 1];
  }
  const std::string vname = ArmEntry(arm_, "velocity_limits");
  const auto data = CustomNumeric(m, vname);
  if (!data || static_cast<int>(data->size()) != n) {
    throw Error(fmt::format(
        "{}: add <numeric name=\"{}\" data=\"...\"/> with {} velocity limits (rad/s), one per "
        "joint of {}",
        where, vname, n, ArmEntry(arm_, "joints")));
  }
  vmax_ = Eigen::Map<const Eigen::VectorXd>(data->data(), n);
  for (int i = 0; i < n; ++i) {
    if (!(vmax_[i] > 0) || !std::isfinite(vmax_[i])) {
      throw Error(fmt::format(
          "{}, {}: the limit of joint '{}' is {:g}; velocity limits must be positive and finite "
          "(rad/s)",
          where, vname, joint_names_[i], vmax_[i]));
    }
  }
  ReadTorqueLimits();
  MarkArmBodies();
}

// motor torque per joint: infinite when a motor on it is unlimited, or when it has none
void Robot::ReadTorqueLimits() {
  const mjModel* m = model_.get();
  torque_limit_.setZero(dof());
  for (int i = 0; i < dof(); ++i) {
    bool limited = true, driven = false;
    for (int u = 0; u < m->nu; ++u) {
      if (m->actuator_trntype[u] != mjTRN_JOINT ||
          m->jnt_qposadr[m->actuator_trnid[2 * u]] != qpos_adr_[i]) {
        continue;
      }
      driven = true;
      limited = limited && m->actuator_ctrllimited[u];
      const double reach = std::min(std::abs(m->actuator_ctrlrange[2 * u]),
                                    std::abs(m->actuator_ctrlrange[2 * u + 1]));
      torque_limit_[i] += std::abs(m->actuator_gear[6 * u]) * reach;
    }
    if (!limited || !driven) torque_limit_[i] = std::numeric_limits<double>::infinity();
  }
}

// a body belongs to the arm when one of the arm's joints is on its path to the world
void Robot::MarkArmBodies() {
  const mjModel* m = model_.get();
  arm_body_.assign(m->nbody, false);
  for (int b = 1; b < m->nbody; ++b) {
    for (int a = b; a > 0 && !arm_body_[b]; a = m->body_parentid[a]) {
      for (int j = m->body_jntadr[a]; j >= 0 && j < m->body_jntadr[a] + m->body_jntnum[a]; ++j) {
        for (int i = 0; i < dof(); ++i) {
          if (m->jnt_qposadr[j] == qpos_adr_[i]) arm_body_[b] = true;
        }
      }
    }
  }
}

void Robot::ReadEndEffector(const std::string& where) {
  const mjModel* m = model_.get();
  const std::string entry = ArmEntry(arm_, "end_effector");
  const auto site = CustomText(m, entry);
  if (!site) {
    throw Error(where + ": add <text name=\"" + entry + "\" data=\"SITE\"/> naming the arm's "
                "end-effector site");
  }
  ee_site_ = mj_name2id(m, mjOBJ_SITE, site->c_str());
  if (ee_site_ < 0) throw Error(where + ", " + entry + ": no site '" + *site + "' in the scene");
  if (!IsArmBody(m->site_bodyid[ee_site_])) {
    throw Error(where + ", " + entry + ": site '" + *site + "' does not move with the arm's joints");
  }
  const std::string axis_entry = ArmEntry(arm_, "approach_axis");
  if (const auto axis = CustomNumeric(m, axis_entry)) {
    const bool ok = axis->size() == 3 && std::isfinite((*axis)[0] + (*axis)[1] + (*axis)[2]);
    const Eigen::Vector3d a = ok ? Eigen::Vector3d(axis->data()) : Eigen::Vector3d::Zero();
    if (!(a.norm() > 1e-9)) {
      throw Error(where + ", " + axis_entry + ": give 3 finite values, not all 0 (a direction "
                  "in the site's frame)");
    }
    approach_axis_ = a.normalized();
  }
}

// pchekov:obstacle:BODY:position_std (1 or 3 values) and :yaw_std (1 value)
void Robot::ReadUncertainObstacles(const std::string& where) {
  const mjModel* m = model_.get();
  const std::string prefix = "pchekov:obstacle:";
  for (int id = 0; id < m->nnumeric + m->ntext; ++id) {
    const bool numeric = id < m->nnumeric;
    const char* raw = numeric ? mj_id2name(m, mjOBJ_NUMERIC, id)
                              : mj_id2name(m, mjOBJ_TEXT, id - m->nnumeric);
    const std::string name = raw ? raw : "";
    if (name.compare(0, prefix.size(), prefix) != 0) continue;
    const auto field = [&](const std::string& f) {
      return name.size() > f.size() && name.compare(name.size() - f.size(), f.size(), f) == 0;
    };
    if (!numeric || !(field(":position_std") || field(":yaw_std"))) {
      throw Error(where + ", " + name + ": write <numeric name=\"pchekov:obstacle:BODY:"
                  "position_std\"> or <numeric name=\"pchekov:obstacle:BODY:yaw_std\">");
    }
  }
  const std::vector<bool> robot = RobotBodies(m, declared_arms_);
  std::vector<std::string> bodies =
      internal::CustomNumericsBetween(m, prefix, ":position_std");
  for (const std::string& b : internal::CustomNumericsBetween(m, prefix, ":yaw_std")) {
    if (std::find(bodies.begin(), bodies.end(), b) == bodies.end()) bodies.push_back(b);
  }
  for (const std::string& body : bodies) {
    UncertainObstacle o;
    o.name = body;
    const std::string position = prefix + body + ":position_std", yaw = prefix + body + ":yaw_std";
    const bool has_position = CustomNumeric(m, position).has_value();
    o.body = ObstacleBody(m, where, has_position ? position : yaw, body, robot);
    if (has_position) {
      const auto data = CustomNumeric(m, position);
      if (data->size() != 1 && data->size() != 3) {
        throw Error(fmt::format("{}, {}: has {} values; give 1 (every axis) or 3 (world x y z), "
                                "in m", where, position, data->size()));
      }
      o.position_std = *NonNegativeEntry(m, where, position, 3);
    }
    if (const auto v = NonNegativeEntry(m, where, yaw, 1)) o.yaw_std = (*v)[0];
    uncertain_obstacles_.push_back(o);
  }
  std::sort(uncertain_obstacles_.begin(), uncertain_obstacles_.end(),
            [](const UncertainObstacle& a, const UncertainObstacle& b) { return a.body < b.body; });
}

Eigen::VectorXd Robot::HomeArm() const {
  Eigen::VectorXd q(dof());
  for (int i = 0; i < dof(); ++i) q[i] = home_qpos_[qpos_adr_[i]];
  return q;
}

DataPtr Robot::MakeData() const {
  DataPtr d(mj_makeData(model_.get()), mj_deleteData);
  if (!d) throw Error("Robot::MakeData: mj_makeData failed for '" + scene_path_ + "'");
  mju_copy(d->qpos, home_qpos_.data(), model_->nq);
  return d;
}

void Robot::SetArm(mjData* d, const Eigen::VectorXd& q) const {
  for (int i = 0; i < dof(); ++i) d->qpos[qpos_adr_[i]] = q[i];
}

Eigen::VectorXd Robot::GetArm(const mjData* d) const {
  Eigen::VectorXd q(dof());
  for (int i = 0; i < dof(); ++i) q[i] = d->qpos[qpos_adr_[i]];
  return q;
}

void Robot::CheckConfiguration(const Eigen::VectorXd& q, const std::string& what,
                               double tolerance) const {
  if (q.size() != dof()) {
    throw Error(fmt::format("{}: expected {} joint values, got {}", what, dof(), q.size()));
  }
  for (int i = 0; i < dof(); ++i) {
    if (!std::isfinite(q[i])) {
      throw Error(fmt::format("{}: joint {} is not finite ({:g})", what, joint_names_[i], q[i]));
    }
    if (q[i] < lower_[i] - tolerance || q[i] > upper_[i] + tolerance) {
      throw Error(fmt::format("{}: joint {} = {:g} rad is outside its limits [{:g}, {:g}]", what,
                              joint_names_[i], q[i], lower_[i], upper_[i]));
    }
  }
}

Eigen::Isometry3d Robot::EndEffectorPose(mjData* d, const Eigen::VectorXd& q) const {
  SetArm(d, q);
  mj_kinematics(model_.get(), d);
  Eigen::Isometry3d X_WE = Eigen::Isometry3d::Identity();
  const mjtNum* p = d->site_xpos + 3 * ee_site_;
  const mjtNum* r = d->site_xmat + 9 * ee_site_;
  X_WE.translation() << p[0], p[1], p[2];
  X_WE.linear() = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r);
  return X_WE;
}

Matrix6Xd Robot::EndEffectorJacobian(mjData* d, const Eigen::VectorXd& q) const {
  const mjModel* m = model_.get();
  SetArm(d, q);
  mj_kinematics(m, d);
  mj_comPos(m, d);
  std::vector<mjtNum> jacp(3 * m->nv), jacr(3 * m->nv);
  mj_jacSite(m, d, jacp.data(), jacr.data(), ee_site_);
  Matrix6Xd J(6, dof());
  for (int i = 0; i < dof(); ++i) {
    for (int r = 0; r < 3; ++r) {
      J(r, i) = jacp[r * m->nv + dof_adr_[i]];
      J(3 + r, i) = jacr[r * m->nv + dof_adr_[i]];
    }
  }
  return J;
}

void Robot::set_noise(NoiseModel noise) {
  noise.Validate(dof(), "Robot::set_noise");
  noise_ = std::move(noise);
}

}  // namespace pchekov
