// Collision and distance queries for the planning arm, backed by mj_collision.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "pchekov/robot.h"

namespace pchekov {

struct CollisionSettings {
  double max_query_distance = 0.30;  // largest query distance Proximities() accepts (m)
  bool obstacle_uncertainty = true;  // sample the scene's uncertain obstacles (false: treat them
                                     // as known at home, obstacle_inputs() 0)
};

// The closest contact between one planning-arm geom and one other geom.
struct Proximity {
  int geom_arm = -1;          // geom on the planning arm
  int geom_other = -1;        // geom it is near (environment, other arm, or the arm itself)
  double distance = 0;        // signed distance (m), negative in penetration
  Eigen::Vector3d p_WA;       // nearest point on geom_arm, world frame (m)
  Eigen::Vector3d p_WB;       // nearest point on geom_other, world frame (m)
  Eigen::Vector3d n_W;        // unit normal from geom_arm towards geom_other, world frame
  Eigen::VectorXd gradient;   // (dof) d distance / d q (m/rad)
};

// Result of a discretized edge check between two configurations.
struct EdgeCheck {
  bool valid = true;         // no checked state collides
  double first_hit = -1;     // interpolation parameter s in [0, 1] of a colliding state, or -1
  int states_checked = 0;    // number of collision checks made
};

// One pose of the scene's uncertain obstacles (Robot::uncertain_obstacles): the world poses of
// the geoms they move, made by CollisionChecker::ObstacleShiftFor. An empty shift is the
// nominal scene.
struct ObstacleShift {
  std::vector<int> geoms;    // geoms of the shifted bodies' subtrees
  std::vector<double> xpos;  // (3 per geom) their world positions (m)
  std::vector<double> xmat;  // (9 per geom) their world orientations, row-major
  double motion = 0;         // bound on how far any point of them moved from home (m)
  bool empty() const { return geoms.empty(); }
};

// Collision queries for one Robot. Every method is thread-safe: each call borrows an mjData
// from an internal pool (or uses the caller's), and the shared mjModels are never written after
// construction. The Robot must outlive the checker.
class CollisionChecker {
  class DataPool;

 public:
  explicit CollisionChecker(const Robot& robot, CollisionSettings settings = {});
  ~CollisionChecker();
  CollisionChecker(const CollisionChecker&) = delete;
  CollisionChecker& operator=(const CollisionChecker&) = delete;

  const Robot& robot() const { return robot_; }

  // An mjData of robot().model() lent from the checker's pool, as robot().MakeData() makes
  // them, for the queries on a caller's mjData; given back when the lease ends. Thread-safe.
  class DataLease {
   public:
    DataLease(DataLease&&) noexcept = default;
    DataLease& operator=(DataLease&&) noexcept = default;
    ~DataLease();
    mjData* get() const { return d_.get(); }

   private:
    friend class CollisionChecker;
    DataLease(DataPool* pool, DataPtr d);
    DataPool* pool_;
    DataPtr d_;
  };
  DataLease BorrowData() const;

  // c(q): true when the arm at q has a contact (margin 0) with anything it may hit: the same
  // answer as mj_collision, from mj_kinematics and MuJoCo's narrow phase on the arm's geom
  // pairs only, stopping at the first contact. q is not validated here (hot path); use
  // Robot::CheckConfiguration on user input.
  bool InCollision(const Eigen::VectorXd& q) const;
  // The same on a caller-owned mjData made by robot().MakeData(); the fastest form. This and
  // the other queries on a caller's mjData leave in it the arm at q and every geom pose as
  // mj_kinematics would; while the other joints are at home, the frames of bodies and sites
  // outside the arm are not updated (run mj_kinematics before using those).
  bool InCollision(mjData* d, const Eigen::VectorXd& q) const;
  // The same with the uncertain obstacles at `shift` instead of home (d keeps the shifted poses).
  bool InCollision(mjData* d, const Eigen::VectorXd& q, const ObstacleShift& shift) const;

  // Standard normal inputs one obstacle draw takes: 4 per uncertain obstacle (x, y, z, yaw).
  int obstacle_inputs() const { return 4 * static_cast<int>(obstacles_.size()); }
  // The obstacles' pose for standard normal inputs z (obstacle_inputs()): obstacle k moves by
  // position_std .* z[4k..4k+2] (world, m) and turns by yaw_std * z[4k+3] (rad) about world z
  // through its body's origin at home. Empty when obstacle_inputs() is 0.
  ObstacleShift ObstacleShiftFor(const double* z) const;
  // The same for translations `dp` (m) and yaws (rad), one per uncertain obstacle (none when
  // obstacle_inputs() is 0). Throws pchekov::Error for other counts.
  ObstacleShift ObstacleShiftOf(const std::vector<Eigen::Vector3d>& dp,
                                const std::vector<double>& yaw) const;

  // "" when q is a valid (right size, finite, within limits) collision-free configuration, else
  // a one-line reason that starts with `what` and names the offending joint or geom pairs.
  std::string WhyInvalid(const Eigen::VectorXd& q, const std::string& what) const;

  // Names of the geom pairs in contact at q (margin 0), arm geom first; empty when free.
  std::vector<std::pair<std::string, std::string>> CollidingPairs(const Eigen::VectorXd& q) const;

  // Every arm-vs-other geom pair whose signed distance at q is below `query_distance` (m), one
  // entry per pair (its closest contact), with gradients. Throws pchekov::Error when
  // query_distance is negative or above settings.max_query_distance.
  std::vector<Proximity> Proximities(const Eigen::VectorXd& q, double query_distance) const;

  // Minimum signed distance at q over all pairs (m), or query_distance when no pair is closer.
  // Throws like Proximities() for a bad query_distance.
  double MinDistance(const Eigen::VectorXd& q, double query_distance) const;
  // The same on a caller-owned mjData made by robot().MakeData(), for query_distance in
  // [0, settings().max_query_distance] (not validated: hot path).
  double MinDistance(mjData* d, const Eigen::VectorXd& q, double query_distance) const;

  // What one distance query at q proves about the configurations around it (see FreeStep).
  struct FreeRegion {
    Eigen::VectorXd q;         // (dof) where it was measured
    double min_distance = 0;   // minimum signed distance at q, capped at the query distance (m)
    Eigen::VectorXd budget;    // (arm geoms) each arm geom's share of the clearance (m): its
                               // distance to any other geom, half of it for two arm geoms
    Eigen::MatrixXd rho;       // (arm geoms x dof) bound on the distance of the geom's points
                               // from each joint's axis at q; 0 where the joint does not move it
                               // (a region belongs to the checker that made it)
  };
  // The query behind FreeStep: distances at q up to query_distance (m, > 0). On a caller-owned
  // mjData made by robot().MakeData() (not validated: hot path).
  FreeRegion Clearance(mjData* d, const Eigen::VectorXd& q, double query_distance) const;
  // The same with the uncertain obstacles at `shift`: the region proves free only for it.
  FreeRegion Clearance(mjData* d, const Eigen::VectorXd& q, double query_distance,
                       const ObstacleShift& shift) const;

  // Largest tau >= 0 such that every state region.q + offset + t * direction with 0 <= t <= tau
  // is collision-free by the region's proof (0 when region.q + offset itself is not covered;
  // infinite when direction is zero and it is). Exact bound: a point of arm geom g moves at
  // most sum_i |dq_i| rho_gi + 1/2 sum_i |dq_i| sum_{j > i} R_j |dq_j| on the straight motion
  // from region.q to region.q + dq, with R the sweep radii (only later joints move a point
  // relative to joint i's axis), and it is in collision only after moving budget_g. With
  // `at_least` > 0 it returns max(at_least, tau), and stops at the first geom that shows tau is
  // no more (a caller raising a step it already has over several regions needs no more).
  // With `obstacle_motion` > 0 (an ObstacleShift's motion, m) every budget is that much smaller:
  // the proof of a region measured at home holds for the obstacles at that shift.
  double FreeStep(const FreeRegion& region, const Eigen::VectorXd& offset,
                  const Eigen::VectorXd& direction, double at_least = 0,
                  double obstacle_motion = 0) const;

  // Number of geom pairs c(q) tests: every arm geom against every geom MuJoCo's filters
  // (contype/conaffinity, same or parent body, <exclude>) let it collide with.
  int pair_count() const { return static_cast<int>(pairs_.size()); }

  // Checks the straight joint-space segment q0 -> q1 at states spaced so that no point of the
  // arm's collision geometry moves more than `resolution` (m) between consecutive checked
  // states (bound: sum_i sweep_radii()[i] * |dq_i|). Both end states are checked.
  EdgeCheck CheckEdge(const Eigen::VectorXd& q0, const Eigen::VectorXd& q1,
                      double resolution) const;
  // The same with the uncertain obstacles at `shift`.
  EdgeCheck CheckEdge(const Eigen::VectorXd& q0, const Eigen::VectorXd& q1, double resolution,
                      const ObstacleShift& shift) const;

  // Upper bound on the distance (m) from joint i's axis to any arm collision geom it moves:
  // a point moves at most sweep_radii()[i] * |dq_i| when joint i turns by dq_i. (dof)
  const Eigen::VectorXd& sweep_radii() const { return sweep_radii_; }

  // Number of states CheckEdge(q0, q1, resolution) checks.
  int EdgeStates(const Eigen::VectorXd& q0, const Eigen::VectorXd& q1, double resolution) const;

  // Geom name, or "geom<id>" when unnamed.
  std::string GeomName(int geom) const;

  const CollisionSettings& settings() const { return settings_; }

 private:
  // a geom pair mj_collision would test, ordered as MuJoCo's collision table wants it
  struct GeomPair {
    int g1 = -1, g2 = -1;          // geom_type[g1] <= geom_type[g2]
    mjfCollision collide = nullptr;
    double margin = 0;             // mj_collision's margin for the pair (m)
    bool both_arm = false;         // both geoms are the arm's (both move)
  };

  static std::vector<GeomPair> ArmPairs(const mjModel* m, const std::vector<bool>& arm_geom);
  // the pairs of one pair of bodies, which a query skips together when each body's geoms lie
  // within a sphere about one of them and the two spheres are farther apart than the margin
  struct PairGroup {
    int center1 = -1, center2 = -1;  // the geoms at the two spheres' centres
    double reach = 0;                // the two radii summed (m; infinite with a plane)
    double margin = 0;               // the largest of its pairs' margins (m)
    bool both_arm = false;           // both bodies are the arm's
    int begin = 0, end = 0;          // its pairs in pairs_
  };
  // sorts `pairs` by body pair, keeping their order within each, and returns the groups
  static std::vector<PairGroup> GroupPairs(const mjModel* m, std::vector<GeomPair>& pairs);
  // calls visit(pair, margin) for the pairs of each group whose spheres are within
  // margin_of(group) (m) of each other, until a call returns true; returns whether one did
  template <typename MarginOf, typename Visit>
  bool VisitNearPairs(const mjData* d, MarginOf margin_of, Visit visit) const;
  // sets the arm to q and computes d's geom poses (and the arm joints' axes and anchors) as
  // mj_kinematics would: while every other joint is at home, only the arm's bodies are
  // recomputed and the rest of the scene is copied from its poses at home
  void ArmKinematics(mjData* d, const Eigen::VectorXd& q) const;
  struct HomePoses;  // the scene at home, for ArmKinematics
  void PlaceObstacles();  // fills obstacles_ (constructor)
  // writes shift's geom poses into d (after ArmKinematics)
  static void ApplyShift(mjData* d, const ObstacleShift& shift);
  bool ArmContact(const mjContact& c) const;  // c involves a planning-arm geom
  bool AnyContact(const mjData* d) const;     // a margin-0 contact of any pair at d's poses
  FreeRegion RegionAt(mjData* d, const Eigen::VectorXd& q, double query_distance) const;
  // the narrow phase of one pair at d's geom poses: contacts within `margin` (m) into `con`
  int Collide(const mjData* d, const GeomPair& pair, double margin, mjContact* con) const;

  const Robot& robot_;
  CollisionSettings settings_;
  ModelPtr distance_model_;  // copy of the robot's model with margins for distance queries
  std::unique_ptr<DataPool> pool_;           // mjData for robot().model()
  std::unique_ptr<DataPool> distance_pool_;  // mjData for distance_model_
  std::vector<bool> arm_geom_;
  std::vector<GeomPair> pairs_;  // grouped by body pair
  std::vector<PairGroup> groups_;
  std::vector<int> joints_;     // (dof) mjModel joint ids of the arm's joints
  std::vector<int> arm_geoms_;  // colliding arm geoms, in FreeRegion's order
  std::vector<int> arm_index_;  // (ngeom) index into arm_geoms_, or -1
  std::vector<std::vector<int>> moved_by_;  // [arm geom k]: the arm joints that move it,
                                            // ascending (base to tip)
  // [arm geom k]: L when moved_by_[k] is the first L arm joints (FreeStep takes the terms of
  // every such geom from one pass over the arm's joints), else -1
  std::vector<int> prefix_of_;
  int longest_prefix_ = 0;  // the largest prefix_of_ value
  Eigen::VectorXd sweep_radii_;
  std::unique_ptr<HomePoses> home_;  // null: ArmKinematics always runs mj_kinematics
  struct ObstacleGeoms {             // what an uncertain obstacle moves, at home
    Eigen::Vector3d origin;          // its body's origin, world (m)
    std::vector<int> geoms;          // the geoms of its subtree
    double reach = 0;                // farthest geom point from origin (m; inf with a plane)
  };
  std::vector<ObstacleGeoms> obstacles_;  // one per robot().uncertain_obstacles(), or none
                                          // without settings.obstacle_uncertainty
  std::vector<double> home_geom_xpos_, home_geom_xmat_;  // (ngeom x 3, 9) at home
};

}  // namespace pchekov
