// Private: how the executor's computed-torque law reaches a model's joints. Shared by the
// executor and the model validation so that both drive the arm the same way.
#pragma once

#include <mujoco/mujoco.h>

#include <Eigen/Core>
#include <vector>

#include "pchekov/robot.h"

namespace pchekov {
namespace internal {

struct JointDrive {
  struct Hold {
    int qpos, dof;
    double home;
  };
  std::vector<int> motor_dof;        // (nu) dof of each plain joint motor, -1 for other actuators
  std::vector<double> motor_gear;    // (nu)
  std::vector<Hold> hold;            // hinge and slide joints outside the arm, held at home
  Eigen::VectorXd implicit_damping;  // (nv) timestep * damping when Euler integrates it implicitly
};

// The drive tables of `m` (its own opt.timestep and integrator). A plain joint motor has a fixed
// gain of 1, no bias, no dynamics, a non-zero gear and a hinge or slide joint as its target.
JointDrive MakeJointDrive(const Robot& robot, const mjModel* m);

}  // namespace internal
}  // namespace pchekov
