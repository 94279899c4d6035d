// Start/goal pairs for experiments, sampled in the regions a scene declares.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "pchekov/collision.h"

namespace pchekov {

// One planning query: collision-free start and goal arm configurations (dof, rad) and their
// end-effector site positions (world frame, m).
struct Query {
  Eigen::VectorXd start, goal;
  Eigen::Vector3d start_ee, goal_ee;
  bool near_limit = false;  // one joint of start or goal lies in the outer 10% of its range
};

// An axis-aligned box in the world frame (m).
struct Box3 {
  Eigen::Vector3d lo, hi;
  bool Contains(const Eigen::Vector3d& p) const {
    return (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all();
  }
};

// Where a scene's queries put the end-effector site, as the scene declares them
// (`pchekov:queries:*`, docs/scenes.md), or derived from the arm's reach when it declares none.
struct QueryRegions {
  Box3 start, goal;                                  // site position of start and goal (m)
  std::optional<Box3> start_exclusion;               // the start's site never lies in this box
  Eigen::Vector3d approach_direction{0, 0, -1};      // the approach axis points about here (world)
  double max_tilt = M_PI;                            // within this angle of it (rad)
  bool either_way = false;                           // each query may swap start and goal region
  bool declared = false;                             // false: derived from the arm's reach
};

// The scene's declared regions. A scene without any `pchekov:queries:` entry gets a box around
// the first planning joint as wide as the arm's reach, for start and goal alike, any
// orientation, and a warning saying so. Throws pchekov::Error naming the scene and the entry
// for a region that is missing (with the other declared), does not hold 6 values or is empty,
// a zero or non-finite approach direction, or a tilt outside [0, pi].
QueryRegions SceneQueryRegions(const Robot& robot);

struct QuerySettings {
  double near_limit_share = 0.1;  // share of queries with a joint in the outer 10% of its range
  double limit_clearance = 0.05;  // no joint closer than this to a limit (rad)
  int ik_seeds = 10;              // IK starts per sampled pose
  int max_poses = 20000;          // sampled poses per configuration before giving up
};

// `count` queries drawn with `seed` in the scene's regions (SceneQueryRegions): end-effector
// positions uniform in the region, the approach axis uniform within max_tilt of the approach
// direction (random turn about it), solved by IK from random seeds, rejected when in collision
// or within limit_clearance of a joint limit; a start whose site lies in the exclusion box is
// drawn again; with either_way, a fair coin picks the region of the start. Same seed, same
// queries. Throws pchekov::Error naming the scene and the region when a configuration cannot be
// found within max_poses samples.
std::vector<Query> SampleQueries(const CollisionChecker& checker, int count, unsigned seed,
                                 const QuerySettings& settings = {});

// JSON array of {"start": [...], "goal": [...], "start_ee": [...], "goal_ee": [...],
// "near_limit": bool}.
std::string QueriesToJson(const std::vector<Query>& queries);
// Parses QueriesToJson's format (start and goal required). Throws pchekov::Error naming `source`
// and the entry for malformed JSON, a missing field, a wrong size or a non-finite value, or a
// value outside the robot's joint limits.
std::vector<Query> QueriesFromJson(const std::string& text, const Robot& robot,
                                   const std::string& source);

}  // namespace pchekov
