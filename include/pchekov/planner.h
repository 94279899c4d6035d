// Deterministic Chekov: a roadmap seed path refined by TrajOpt.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "pchekov/collision.h"
#include "pchekov/roadmap.h"
#include "pchekov/trajopt.h"

namespace pchekov {

struct ChekovSettings {
  TrajOptSettings trajopt;
  int roadmap_paths = 2;             // roadmap seed paths to try, shortest first
  bool straight_line_seed = true;    // then try the straight line from start to goal
};

enum class PlanStatus {
  kSuccess,
  kInvalidStart,      // wrong size, non-finite, out of limits, or in collision
  kInvalidGoal,       // the same for the goal
  kNoRoadmapPath,     // start and goal not connected through the roadmap, and no seed worked
  kOptimizerFailure,  // TrajOpt failed from every seed
  kTimeLimit,         // the context's deadline came first
};
std::string ToString(PlanStatus status);

// Wall-clock time of each stage (s).
struct PlanTimings {
  double validation = 0;
  double roadmap_query = 0;
  double trajopt = 0;
  double total = 0;
  // parts of trajopt, summed over the seeds tried: Ipopt subproblems, distance linearizations
  // and edge checks (TrajOptResult)
  double trajopt_subproblems = 0;
  double trajopt_distances = 0;
  double trajopt_edge_checks = 0;
};

struct PlanResult {
  PlanStatus status = PlanStatus::kInvalidStart;
  std::string message;       // why it failed, or which seed succeeded
  Trajectory trajectory;     // the nominal trajectory (on success)
  std::vector<double> clearance;  // (T) minimum signed distance per waypoint (m)
  double cost = 0;           // TrajOpt objective
  std::string seed;          // "roadmap path 1", "roadmap path 2", "straight line"
  int seeds_tried = 0;
  int trajopt_iterations = 0;  // summed over the seeds tried
  int qp_iterations = 0;       // subproblem solver iterations, summed over the seeds tried
  PlanTimings timings;
};

// The deterministic planner. Thread-safe: Plan() may run on many threads at once.
class Chekov {
 public:
  // The checker and roadmap must outlive the planner.
  Chekov(const CollisionChecker& checker, const Roadmap& roadmap, ChekovSettings settings = {});

  // Plans from start to goal: roadmap seed paths shortest first, then the straight line, each
  // refined by TrajOpt until one succeeds, or until the context's deadline (kTimeLimit); a
  // cancelled context throws pchekov::Stopped.
  PlanResult Plan(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                  const Context& context = {}) const;
  // The same with p-Chekov's per-waypoint hit-in distances (T or empty) and penalized
  // configurations.
  PlanResult Plan(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                  const std::vector<double>& hit_in,
                  const std::vector<ConfigurationPenalty>& penalties,
                  const Context& context = {}) const;

  const ChekovSettings& settings() const { return settings_; }

 private:
  const CollisionChecker& checker_;
  const Roadmap& roadmap_;
  ChekovSettings settings_;
};

}  // namespace pchekov
