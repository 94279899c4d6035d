// The comparison baseline: OMPL RRTConnect with path simplification alone (no optimization, no
// time parameterization).
#pragma once

#include <Eigen/Core>
#include <string>

#include "pchekov/collision.h"
#include "pchekov/path.h"

namespace pchekov {

struct RrtConnectSettings {
  double time_limit = 5.0;        // wall-clock limit for planning plus simplification (s)
  double range = 0;               // RRTConnect's maximum extension (rad); 0 = OMPL's default
  double edge_resolution = 0.01;  // edge check resolution: max motion of any arm point (m)
  bool simplify = true;           // run ompl::geometric::PathSimplifier on the solution
  unsigned seed = 1;              // sampling and simplification seed; same seed, same path
};

struct RrtConnectResult {
  bool success = false;
  Path path;                    // start to goal (each dof x 1, rad); empty unless success
  double plan_seconds = 0;      // RRTConnect solve (s)
  double simplify_seconds = 0;  // path simplification (s)
  double total_seconds = 0;     // the whole call, validation and final edge checks included (s)
  std::string message;          // why it failed, or the path's size
};

// Plans from start to goal with OMPL's RRTConnect in the joint-limit box, using the checker's
// InCollision as the state validity check and CheckEdge at settings.edge_resolution as the
// motion check, then shortens the path with ompl::geometric::PathSimplifier::simplify (vertex
// reduction, shortcutting, B-spline smoothing) within the time RRTConnect left of
// settings.time_limit. Single-threaded and deterministic for settings.seed (all random draws
// come from generators seeded with it) as long as the time limit is not reached.
//
// On success the path begins exactly at start, ends exactly at goal, and each of its segments
// passes CheckEdge at settings.edge_resolution (verified before returning). An invalid start or
// goal (wrong size, non-finite, outside the joint limits, in collision), no solution within the
// time limit, or settings out of range (time_limit or edge_resolution not > 0) give
// success = false with a message naming the cause; nothing is thrown for them.
RrtConnectResult PlanRrtConnect(const CollisionChecker& checker, const Eigen::VectorXd& start,
                                const Eigen::VectorXd& goal,
                                const RrtConnectSettings& settings = {});

}  // namespace pchekov
