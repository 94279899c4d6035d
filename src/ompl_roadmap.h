// Private adapter between pchekov and OMPL's roadmap planners (no OMPL types here).
#pragma once

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "pchekov/collision.h"
#include "pchekov/roadmap.h"

namespace pchekov {
namespace internal {

// The OMPL planners a roadmap can be grown with. Roadmap::Build uses kPrm; the others exist so
// that `pchekov roadmap --compare` can measure the choice.
enum class RoadmapPlanner {
  kPrm,      // ompl::geometric::PRM: every edge checked as it is added
  kLazyPrm,  // ompl::geometric::LazyPRM: edges added unchecked, then all checked in parallel
  kSpars,    // ompl::geometric::SPARS: sparse spanner, grown until max failures or `nodes`
};

const char* PlannerName(RoadmapPlanner planner);

// A grown roadmap as plain data.
struct RoadmapGraph {
  std::vector<Eigen::VectorXd> milestones;  // each dof x 1 (rad), in sampling order
  std::vector<std::pair<int, int>> edges;   // milestone indices, each pair once
  long samples = 0;                         // configurations drawn from the sampler
  long edge_checks = 0;                     // CheckEdge calls made while growing
  double grow_seconds = 0;                  // wall time to grow the graph (s)
  double validate_seconds = 0;              // kLazyPrm: wall time to check its edges (s)
  int threads = 1;                          // threads that checked edges
};

// Grows a roadmap with `planner` in the checker's scene, deterministic for settings.seed: the
// planner runs single-threaded; kLazyPrm then checks its candidate edges on `threads` threads
// (independent checks, so the result does not depend on the thread count). kPrm and kLazyPrm
// stop at exactly settings.nodes milestones and give the same graph; kSpars stops when its
// spanner has settings.nodes milestones, after its max-failure count, or after `time_limit`
// seconds. Throws pchekov::Error when free configurations are too rare to reach settings.nodes
// (kPrm, kLazyPrm).
RoadmapGraph GrowRoadmap(const CollisionChecker& checker, const RoadmapSettings& settings,
                         RoadmapPlanner planner, int threads = 1, double time_limit = 600.0);

// One OMPL RRTConnect solve and its simplification, as plain data (for src/baseline.cc).
struct RrtConnectRun {
  bool solved = false;                // RRTConnect found an exact solution within time_limit
  std::vector<Eigen::VectorXd> path;  // each dof x 1 (rad), start to goal; empty unless solved
  double plan_seconds = 0;            // wall time of the RRTConnect solve (s)
  double simplify_seconds = 0;        // wall time of og::PathSimplifier::simplify (s)
  std::string message;                // why it failed, or what was done
};

// Runs og::RRTConnect from start to goal on the same state space, seeded sampler, validity
// checker and CheckEdge motion validator as GrowRoadmap (exact nearest neighbours, so that the
// result depends only on `seed`), then, when `simplify`, og::PathSimplifier::simplify within
// the rest of `time_limit` (s). range <= 0 keeps OMPL's default. start and goal must be valid
// and collision-free (not checked here). Single-threaded.
RrtConnectRun RunRrtConnect(const CollisionChecker& checker, const Eigen::VectorXd& start,
                            const Eigen::VectorXd& goal, double time_limit, double range,
                            double edge_resolution, bool simplify, unsigned seed);

}  // namespace internal

}  // namespace pchekov
