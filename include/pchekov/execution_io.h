// Executions as JSON files: what `pchekov execute` writes and the renderer and the experiment
// read.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "pchekov/robot.h"

namespace pchekov {

// A Clopper-Pearson 95% interval of a collision rate.
struct CollisionRate {
  int collisions = 0;
  int runs = 0;
  double rate = 0;   // collisions / runs
  double lower = 0;  // 95% interval
  double upper = 0;
};

// One noisy execution of a plan in full dynamics.
struct ExecutionRun {
  int index = 0;                      // run number in the batch
  std::uint64_t seed = 0;             // this run's own seed (derived from the batch seed)
  bool collided = false;              // continuous time: a contact at any physics step
  double first_collision_time = -1;   // (s) first contact, -1 when none
  std::vector<std::string> first_collision_geoms;  // the two geoms of the first contact
  bool collided_discrete = false;     // a contact at a waypoint time
  int first_collision_waypoint = -1;  // first waypoint in contact, -1 when none
  std::vector<int> colliding_waypoints;  // every waypoint in contact (discrete time)
  double max_position_error = 0;      // max over time of |q - q*| (rad, Euclidean, arm joints)
  double max_end_effector_error = 0;  // max over time of the site's position error (m)
  std::vector<std::string> warnings;  // MuJoCo warnings raised during the run (instability...)
  int saturated_steps = 0;            // physics steps where a planning-arm motor hit its limit
  double end_time = 0;                // (s) when the run ended: the duration unless it stopped
  std::vector<Eigen::Vector3d> end_effector_trace;  // site position every trace_dt (m, world)
  // (T; fewer when the run stopped early) true [q - q*; qd - qd*] at waypoints (2 dof)
  std::vector<Eigen::VectorXd> waypoint_deviation;
  std::vector<Eigen::VectorXd> waypoint_estimate;   // (same) the Kalman filter's xh_t (2 dof)
};

// The saved form of a batch (format version 1). README.md documents every field.
struct ExecutionFile {
  int version = 1;
  std::string scene;
  std::string model_hash;     // Robot::model_hash() of the scene
  std::string plan;           // path of the plan file executed
  std::string planner;        // the plan's planner ("chekov" or "p-chekov")
  double chance = 0.1;        // Delta the rule below is applied with
  std::uint64_t seed = 0;     // batch seed
  double physics_timestep = 0;  // (s)
  double trace_dt = 0;        // spacing of end_effector_trace samples (s)
  double dt = 0;              // waypoint spacing dT of the plan (s)
  bool stop_at_first_collision = false;
  bool contact_forces = false;  // contacts simulated (true) or only detected (false)
  std::string gains;          // where the LQR and Kalman gains came from: "plan" or "recomputed"
  CollisionRate continuous_collision_rate;
  CollisionRate discrete_collision_rate;
  bool satisfies_continuous = false;  // continuous rate <= 1.5 chance (the paper's rule)
  bool satisfies_discrete = false;
  double seconds = 0;         // wall-clock time of the batch
  std::vector<ExecutionRun> runs;
};

std::string ExecutionToJson(const ExecutionFile& execution);

// Parses ExecutionToJson's output. Throws pchekov::Error naming `source` and the field for
// malformed JSON, an unsupported version, a missing or mistyped field, or non-finite values.
ExecutionFile ExecutionFromJson(const std::string& text, const std::string& source);

// Throws pchekov::Error unless `execution` was made in `robot`'s scene (model hash).
void CheckExecutionMatches(const ExecutionFile& execution, const Robot& robot,
                           const std::string& source);

}  // namespace pchekov
