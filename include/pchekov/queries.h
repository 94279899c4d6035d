// Start/goal pairs for experiments, sampled over the table as in the paper's scenarios.
#pragma once

#include <Eigen/Core>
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

struct QuerySettings {
  Eigen::Vector3d region_min{0.50, -0.70, -0.08};  // end-effector sampling box, world (m)
  Eigen::Vector3d region_max{0.85, 0.00, 0.25};    // (0.07-0.40 m above the table top)
  double max_tilt = 0.5235987755982988;  // gripper axis within this angle of straight down (rad)
  double near_limit_share = 0.1;  // share of queries with a joint in the outer 10% of its range
  double limit_clearance = 0.05;  // no joint closer than this to a limit (rad)
  int ik_seeds = 10;              // IK starts per sampled pose
  int max_poses = 20000;          // sampled poses per configuration before giving up
};

// The scene's layout, recognized by geom names: a geom "pole", or geoms "container_floor" and
// "container_wall_xn", else generic.
enum class SceneKind { kPole, kContainer, kGeneric };
SceneKind DetectSceneKind(const mjModel* m);

// `count` queries drawn with `seed`: end-effector positions uniform in the region with the
// gripper pointing down (random yaw), solved by IK from random seeds, rejected when in
// collision or within limit_clearance of a joint limit. Pole scene: start and goal on opposite
// sides of the pole (y < pole - 0.10 and y > pole + 0.10). Container scene: the goal inside the
// container (0.06-0.12 m above its floor, >= 0.06 m from its walls), the start over the table
// outside it. Same seed, same queries. Throws pchekov::Error when a configuration cannot be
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
