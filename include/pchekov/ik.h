// Inverse kinematics of the planning arm's end-effector site.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>

#include "pchekov/robot.h"

namespace pchekov {

struct IkSettings {
  int max_iterations = 200;
  double position_tolerance = 1e-4;  // m
  double angle_tolerance = 1e-3;     // rad
  double damping = 0.05;             // damped least squares lambda
  double max_step = 0.2;             // largest joint step per iteration (rad)
};

// Damped least-squares IK from `seed` to the site pose X_WT (world frame), keeping every joint
// inside its limits; joints flagged in `frozen` (dof, optional) keep their seed value. Returns
// the configuration, or nullopt when it does not converge within tolerance.
std::optional<Eigen::VectorXd> SolveIk(const Robot& robot, mjData* d, const Eigen::Isometry3d& X_WT,
                                       const Eigen::VectorXd& seed, const IkSettings& settings = {},
                                       const std::vector<bool>& frozen = {});

}  // namespace pchekov
