#include "pchekov/robot.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

#include "pchekov/error.h"
#include "pchekov/mujoco_log.h"

namespace pchekov {
namespace {

const char* const kJointSuffixes[] = {"s0", "s1", "e0", "e1", "w0", "w1", "w2"};

std::string FormatValue(double v) {
  std::ostringstream out;
  out.precision(6);
  out << v;
  return out.str();
}

std::string HashModel(const mjModel* m) {
  std::vector<unsigned char> buffer(mj_sizeModel(m));
  mj_saveModel(m, nullptr, buffer.data(), static_cast<int>(buffer.size()));
  uint64_t hash = 1469598103934665603ull;
  for (unsigned char byte : buffer) hash = (hash ^ byte) * 1099511628211ull;
  char hex[17];
  std::snprintf(hex, sizeof(hex), "%016llx", static_cast<unsigned long long>(hash));
  return hex;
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

Robot::Robot(ModelPtr model, std::string scene_path, std::string arm)
    : model_(std::move(model)), scene_path_(std::move(scene_path)), arm_(std::move(arm)) {
  const mjModel* m = model_.get();
  const int n = sizeof(kJointSuffixes) / sizeof(kJointSuffixes[0]);
  lower_.resize(n);
  upper_.resize(n);
  vmax_.resize(n);
  arm_body_.assign(m->nbody, false);
  for (int i = 0; i < n; ++i) {
    const std::string name = arm_ + "_" + kJointSuffixes[i];
    const int j = mj_name2id(m, mjOBJ_JOINT, name.c_str());
    if (j < 0) {
      throw Error("Robot::Load: scene '" + scene_path_ + "' has no joint '" + name + "'");
    }
    if (m->jnt_type[j] != mjJNT_HINGE || !m->jnt_limited[j]) {
      throw Error("Robot::Load: joint '" + name + "' in '" + scene_path_ +
                  "' must be a limited hinge");
    }
    joint_names_.push_back(name);
    qpos_adr_.push_back(m->jnt_qposadr[j]);
    dof_adr_.push_back(m->jnt_dofadr[j]);
    lower_[i] = m->jnt_range[2 * j];
    upper_[i] = m->jnt_range[2 * j + 1];
    const std::string vname = "velocity_limit_" + name;
    const int v = mj_name2id(m, mjOBJ_NUMERIC, vname.c_str());
    if (v < 0 || m->numeric_size[v] != 1 || !(m->numeric_data[m->numeric_adr[v]] > 0)) {
      throw Error("Robot::Load: scene '" + scene_path_ + "' has no positive <numeric name='" +
                  vname + "'>");
    }
    vmax_[i] = m->numeric_data[m->numeric_adr[v]];
  }
  // motor torque per joint: infinite when a motor on it is unlimited, or when it has none
  torque_limit_.setZero(n);
  for (int i = 0; i < n; ++i) {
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
  // a body belongs to the arm when one of the arm's joints is on its path to the world
  for (int b = 1; b < m->nbody; ++b) {
    for (int a = b; a > 0 && !arm_body_[b]; a = m->body_parentid[a]) {
      for (int j = m->body_jntadr[a]; j >= 0 && j < m->body_jntadr[a] + m->body_jntnum[a]; ++j) {
        for (int i = 0; i < n; ++i) {
          if (m->jnt_qposadr[j] == qpos_adr_[i]) arm_body_[b] = true;
        }
      }
    }
  }
  const std::string site = arm_ + "_gripper";
  ee_site_ = mj_name2id(m, mjOBJ_SITE, site.c_str());
  if (ee_site_ < 0) {
    throw Error("Robot::Load: scene '" + scene_path_ + "' has no site '" + site + "'");
  }
  const int key = mj_name2id(m, mjOBJ_KEY, "home");
  if (key < 0) {
    throw Error("Robot::Load: scene '" + scene_path_ + "' has no keyframe 'home'");
  }
  model_hash_ = HashModel(m);
  home_qpos_ = Eigen::Map<const Eigen::VectorXd>(m->key_qpos + key * m->nq, m->nq);
  spdlog::debug("loaded '{}': nq={} nv={} nu={} ngeom={}", scene_path_, m->nq, m->nv, m->nu,
                m->ngeom);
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
    throw Error(what + ": expected " + std::to_string(dof()) + " joint values, got " +
                std::to_string(q.size()));
  }
  for (int i = 0; i < dof(); ++i) {
    if (!std::isfinite(q[i])) {
      throw Error(what + ": joint " + joint_names_[i] + " is not finite (" + FormatValue(q[i]) +
                  ")");
    }
    if (q[i] < lower_[i] - tolerance || q[i] > upper_[i] + tolerance) {
      throw Error(what + ": joint " + joint_names_[i] + " = " + FormatValue(q[i]) +
                  " rad is outside its limits [" + FormatValue(lower_[i]) + ", " +
                  FormatValue(upper_[i]) + "]");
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

}  // namespace pchekov
