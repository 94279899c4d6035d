// The robot: a scene's mjModel and its planning arm, as the scene declares it (docs/scenes.md).
#pragma once

#include <mujoco/mujoco.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "pchekov/noise.h"

namespace pchekov {

using ModelPtr = std::unique_ptr<mjModel, decltype(&mj_deleteModel)>;
using DataPtr = std::unique_ptr<mjData, decltype(&mj_deleteData)>;

using Matrix6Xd = Eigen::Matrix<double, 6, Eigen::Dynamic>;

// An obstacle body whose pose is uncertain (`pchekov:obstacle:BODY:*`, docs/scenes.md): its
// subtree moves rigidly by a Gaussian world translation and a Gaussian yaw about the world z
// axis through the body's origin at home.
struct UncertainObstacle {
  int body = -1;                                           // mjModel body id
  std::string name;                                        // the body's name
  Eigen::Vector3d position_std = Eigen::Vector3d::Zero();  // (3) world x, y, z (m)
  double yaw_std = 0;                                      // (rad)
};

// A loaded scene and its planning arm. The mjModel is shared read-only by every thread; each
// thread makes its own mjData with MakeData(). Move-only.
class Robot {
 public:
  // Loads the scene MJCF at `scene_path` and the planning arm it declares in its <custom>
  // entries (docs/scenes.md): `arm` names one of the declared arms; "" takes the scene's
  // `pchekov:planning_arm`, or its only arm. Throws pchekov::Error naming the file for a missing
  // file or bad XML (MuJoCo's message included), and naming the entry and what to write instead
  // for a missing or bad declaration: no arm, an unknown arm, a joint that does not exist, is
  // not a hinge or has no range, a joint driven by an actuator other than a torque motor, a
  // missing or non-positive velocity limit, a missing end-effector site, a bad approach axis or
  // noise entry, a bad uncertain-obstacle entry (a std that is negative, not finite or of the
  // wrong count, a body that does not exist, has joints or is part of the robot), or no keyframe
  // `home`.
  static Robot Load(const std::string& scene_path, const std::string& arm = "");

  const mjModel* model() const { return model_.get(); }
  const std::string& scene_path() const { return scene_path_; }
  const std::string& arm() const { return arm_; }
  // Every arm the scene declares, in the file's order.
  const std::vector<std::string>& declared_arms() const { return declared_arms_; }
  // The scene's `pchekov:title`, or its file name without folder and extension.
  const std::string& title() const { return title_; }
  // 64-bit FNV-1a hash (16 hex digits) of the compiled model (mj_saveModel bytes): equal for
  // equal scenes, whatever files they were split into; identifies the scene in saved files.
  const std::string& model_hash() const { return model_hash_; }

  // Number of planning-arm joints.
  int dof() const { return static_cast<int>(joint_names_.size()); }
  const std::vector<std::string>& joint_names() const { return joint_names_; }
  const Eigen::VectorXd& lower_limits() const { return lower_; }      // (dof) rad
  const Eigen::VectorXd& upper_limits() const { return upper_; }      // (dof) rad
  const Eigen::VectorXd& velocity_limits() const { return vmax_; }    // (dof) rad/s
  // (dof) N m: what the motors on each joint can exert (|gear| times the smaller end of a
  // limited ctrlrange, summed over the joint's motors); infinity for a joint with no motor or
  // with an unlimited one
  const Eigen::VectorXd& torque_limits() const { return torque_limit_; }
  const std::vector<int>& qpos_address() const { return qpos_adr_; }  // (dof) into qpos
  const std::vector<int>& dof_address() const { return dof_adr_; }    // (dof) into qvel
  int end_effector_site() const { return ee_site_; }
  // Unit vector in the end-effector site's frame that points out of the tool.
  const Eigen::Vector3d& approach_axis() const { return approach_axis_; }
  // The noise model of the robot's executions: the declared one (`pchekov:noise:*`, sized for
  // the planning arm; entries it does not declare take NoiseModel::Default's values) unless
  // set_noise() replaced it.
  const NoiseModel& noise() const { return noise_; }
  // Replaces the noise model the planner, LQG-MP and the executor assume for this robot (e.g.
  // the declared one, scaled). Throws pchekov::Error for a model that NoiseModel::Validate
  // refuses, leaving the robot unchanged.
  void set_noise(NoiseModel noise);

  // True when body `body` is a link of the planning arm (moves with one of its joints).
  bool IsArmBody(int body) const { return arm_body_[body]; }

  // The obstacles whose poses the scene declares uncertain, in body order; empty when none.
  const std::vector<UncertainObstacle>& uncertain_obstacles() const {
    return uncertain_obstacles_;
  }

  // The home keyframe: full qpos (nq) and the planning-arm part of it (dof).
  const Eigen::VectorXd& home_qpos() const { return home_qpos_; }
  Eigen::VectorXd HomeArm() const;

  // A fresh mjData at the home keyframe (all joints), owned by the caller.
  DataPtr MakeData() const;

  // Writes the arm configuration q (dof) into d->qpos; other joints are untouched.
  void SetArm(mjData* d, const Eigen::VectorXd& q) const;
  // Reads the arm configuration (dof) from d->qpos.
  Eigen::VectorXd GetArm(const mjData* d) const;

  // Throws pchekov::Error when q has the wrong size, a non-finite value, or a value outside the
  // joint limits (by more than `tolerance` rad); `what` names q in the message ("start", ...).
  void CheckConfiguration(const Eigen::VectorXd& q, const std::string& what,
                          double tolerance = 1e-9) const;

  // Pose of the end-effector site in the world frame (X_WE) at arm configuration q; runs
  // mj_kinematics on d.
  Eigen::Isometry3d EndEffectorPose(mjData* d, const Eigen::VectorXd& q) const;
  // Jacobian (6 x dof) of the end-effector site at q, world frame: rows 0-2 linear velocity
  // (m/rad), rows 3-5 angular velocity (rad/rad). Runs mj_kinematics and mj_comPos on d.
  Matrix6Xd EndEffectorJacobian(mjData* d, const Eigen::VectorXd& q) const;

 private:
  Robot(ModelPtr model, std::string scene_path, const std::string& arm);
  // the construction steps: the planning joints and their limits, the end-effector site
  void ReadJoints(const std::string& where);
  void ReadTorqueLimits();
  void MarkArmBodies();
  void ReadEndEffector(const std::string& where);
  void ReadUncertainObstacles(const std::string& where);

  ModelPtr model_;
  std::string scene_path_;
  std::string arm_;
  std::vector<std::string> declared_arms_;
  std::string title_;
  std::string model_hash_;
  std::vector<std::string> joint_names_;
  std::vector<int> qpos_adr_, dof_adr_;
  Eigen::VectorXd lower_, upper_, vmax_, torque_limit_;
  Eigen::VectorXd home_qpos_;
  std::vector<bool> arm_body_;
  int ee_site_ = -1;
  Eigen::Vector3d approach_axis_ = Eigen::Vector3d::UnitZ();
  NoiseModel noise_;
  std::vector<UncertainObstacle> uncertain_obstacles_;
};

}  // namespace pchekov
