// The noise model of an execution: how uncertain the arm's initial state, its motion and its
// observations are. Robots declare theirs (Robot::noise()); LQG-MP and the executor use it.
#pragma once

#include <Eigen/Core>
#include <string>

namespace pchekov {

// Gaussian uncertainty of the execution. The process noise is continuous-time white noise on
// each joint's acceleration (the executor injects it at every physics step as the generalized
// force M(q) w); over one waypoint interval dT it adds to the deviation [q; qd] of a joint the
// covariance psd * [[dT^3/3, dT^2/2], [dT^2/2, dT]]. Observations arrive at every control step
// after the first (LqgSettings; by default, every waypoint): the end-effector site pose seen by
// a camera (world-frame position, and orientation as a world-frame rotation vector of
// R_obs R_nominal^T), each component with independent noise, and, when encoder_std > 0, the
// joint positions.
struct NoiseModel {
  Eigen::VectorXd initial_position_std;  // (dof) std of the initial joint positions (rad)
  Eigen::VectorXd initial_velocity_std;  // (dof) std of the initial joint velocities (rad/s)
  Eigen::VectorXd acceleration_psd;      // (dof) acceleration noise density (rad^2/s^3)
  double camera_position_std = 0.01;     // end-effector position observation noise (m)
  double camera_orientation_std = 0.05;  // end-effector orientation observation noise (rad)
  double encoder_std = 0;                // joint encoder noise (rad); 0 = no encoders

  // The built-in base values for an arm with `dof` joints, taken where a robot declares no noise
  // model of its own (Robot::noise()); they are Baxter's, calibrated so that deterministic
  // Chekov plans collide in 20-45% of noisy executions:
  // initial_position_std 0.0125 rad, initial_velocity_std 0.0125 rad/s, acceleration_psd
  // 7.8125e-4 rad^2/s^3 on every joint, camera_position_std 0.0125 m, camera_orientation_std
  // 0.0625 rad and encoder_std 0.025 rad (1.25 x the first guess, which gave a steady per-joint
  // position std of about 0.011, 0.015 and 0.018 rad for dT = 0.1, 0.2 and 0.3 s along Baxter
  // trajectories of T = 20 waypoints).
  // Encoders are on because the 6-d camera alone cannot observe the self-motion of an arm with
  // more than 6 joints, whose uncertainty then grows without bound (double-integrated random
  // walk). Throws pchekov::Error when dof <= 0.
  static NoiseModel Default(int dof);
  // This model with every standard deviation multiplied by `factor` (acceleration_psd, a
  // variance density, by factor^2). Throws pchekov::Error unless factor is positive and finite.
  NoiseModel Scaled(double factor) const;
  // Number of observation components: 6, plus dof with encoders.
  int observation_size(int dof) const { return encoder_std > 0 ? 6 + dof : 6; }
  // Throws pchekov::Error naming `caller` and the field when a size is not `dof`, a value is
  // negative or non-finite, or a camera std is zero (LQG-MP's observation covariance must be
  // positive definite; `allow_zero_camera` lets an executor simulate a noise-free camera).
  void Validate(int dof, const std::string& caller = "NoiseModel::Validate",
                bool allow_zero_camera = false) const;
};

}  // namespace pchekov
