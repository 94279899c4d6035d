// Joint-space paths and time-parameterized trajectories of the planning arm.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace pchekov {

// A sequence of arm configurations (each dof x 1, rad).
using Path = std::vector<Eigen::VectorXd>;

// Sum of the Euclidean joint-space lengths of the path's segments (rad).
double PathLength(const Path& path);

// `count` configurations spaced evenly by joint-space arc length along `path` (count >= 2),
// first and last equal to the path's ends.
Path Resample(const Path& path, int count);

// A nominal trajectory: waypoints every dt seconds, with the velocities and accelerations that
// the double-integrator model and the executor use (each dof x 1).
struct Trajectory {
  double dt = 0;                     // waypoint spacing (s)
  std::vector<Eigen::VectorXd> q;    // positions (rad)
  std::vector<Eigen::VectorXd> qd;   // velocities (rad/s)
  std::vector<Eigen::VectorXd> qdd;  // accelerations (rad/s^2), the nominal controls u_t
  int size() const { return static_cast<int>(q.size()); }
  double duration() const { return dt * (size() - 1); }
};

// Throws pchekov::Error naming `caller` unless `trajectory` has at least 2 waypoints, a finite
// dt > 0, as many velocities and accelerations as positions, and finite positions and
// velocities of `dof` joints at every waypoint.
void CheckTrajectory(const Trajectory& trajectory, int dof, const std::string& caller);

// Time parameterization: the clamped cubic spline through waypoints `q` spaced `dt` apart that
// starts and ends at rest; qd and qdd are its derivatives at the waypoints.
Trajectory TimeParameterize(const Path& q, double dt);

// The trajectory's reference at time t (s), clamped to [0, duration]: the cubic Hermite piece
// through the neighbouring waypoints' q and qd (equal to the spline above).
struct TrajectoryPoint {
  Eigen::VectorXd q, qd, qdd;
};
TrajectoryPoint Sample(const Trajectory& trajectory, double t);

}  // namespace pchekov
