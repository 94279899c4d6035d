// Slowing a trajectory down until the arm's motors can follow it.
#pragma once

#include "pchekov/path.h"
#include "pchekov/robot.h"

namespace pchekov {

// The torque that the executor's computed-torque controller needs at one point of a nominal
// motion, split by how it scales when the motion is slowed by a factor k (velocities / k,
// accelerations / k^2): tau(k) = hold + damping / k + dynamic / k^2, per arm joint (N m).
struct TorqueSplit {
  Eigen::VectorXd hold;     // gravity and springs: needed at rest
  Eigen::VectorXd damping;  // joint damping D qd
  Eigen::VectorXd dynamic;  // M qdd (with the implicit-damping term h D qdd) plus Coriolis
};

// Inverse dynamics of the planning arm at (q, qd, qdd) with every other joint at its home
// position and at rest, on the caller's mjData (made by robot.MakeData()).
TorqueSplit ArmTorques(const Robot& robot, mjData* d, const Eigen::VectorXd& q,
                       const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd);

// The smallest waypoint spacing >= trajectory.dt at which the same waypoints, re-parameterized
// by TimeParameterize, keep every arm joint's motion torque within `fraction` of what its motor
// has left after holding the arm: |damping_i| / k + |dynamic_i| / k^2 <= fraction (L_i -
// |hold_i|), at every waypoint and every segment's midpoint (the cubic spline's accelerations
// are extreme at the waypoints, its velocities may be between them). L is
// Robot::torque_limits(); the rest of the motor's range is left to feedback and noise. A joint
// whose hold torque alone reaches L cannot be helped by slowing down: it is skipped, with a
// warning. Throws pchekov::Error for fraction outside (0, 1] or a trajectory of the wrong size.
double TorqueFeasibleDt(const Robot& robot, const Trajectory& trajectory, double fraction);

}  // namespace pchekov
