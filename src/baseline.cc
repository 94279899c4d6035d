#include "pchekov/baseline.h"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <chrono>

#include "ompl_roadmap.h"
#include "pchekov/error.h"
#include "timing.h"

namespace pchekov {

RrtConnectResult PlanRrtConnect(const CollisionChecker& checker, const Eigen::VectorXd& start,
                                const Eigen::VectorXd& goal, const RrtConnectSettings& settings) {
  const auto t0 = Clock::now();
  RrtConnectResult result;
  auto finish = [&](bool success, std::string message) {
    result.success = success;
    result.message = std::move(message);
    if (!success) result.path.clear();
    result.total_seconds = Since(t0);
    spdlog::info("rrtconnect: {} ({}) in {:.3f} s: plan {:.3f} s, simplify {:.3f} s",
                 success ? "success" : "failure", result.message, result.total_seconds,
                 result.plan_seconds, result.simplify_seconds);
    return result;
  };

  // validation
  if (!(settings.time_limit > 0)) {
    return finish(false, fmt::format("PlanRrtConnect: time_limit must be > 0 s, got {:g}",
                                     settings.time_limit));
  }
  if (!(settings.edge_resolution > 0)) {
    return finish(false, fmt::format("PlanRrtConnect: edge_resolution must be > 0 m, got {:g}",
                                     settings.edge_resolution));
  }
  if (std::string why = checker.WhyInvalid(start, "start"); !why.empty()) return finish(false, why);
  if (std::string why = checker.WhyInvalid(goal, "goal"); !why.empty()) return finish(false, why);

  // plan and simplify
  internal::RrtConnectRun run =
      internal::RunRrtConnect(checker, start, goal, settings.time_limit, settings.range,
                              settings.edge_resolution, settings.simplify, settings.seed);
  result.plan_seconds = run.plan_seconds;
  result.simplify_seconds = run.simplify_seconds;
  if (!run.solved) return finish(false, run.message);
  if (run.path.size() < 2 || run.path.front() != start || run.path.back() != goal) {
    return finish(false, "PlanRrtConnect: OMPL's path does not join start and goal exactly");
  }
  result.path = std::move(run.path);

  // the motion validator is CheckEdge, but the simplifier's b-spline step moves states: check
  // the result once more
  for (size_t k = 0; k + 1 < result.path.size(); ++k) {
    const EdgeCheck edge =
        checker.CheckEdge(result.path[k], result.path[k + 1], settings.edge_resolution);
    if (!edge.valid) {
      return finish(false, fmt::format("PlanRrtConnect: simplified segment {} fails the edge "
                                       "check at s = {:g}",
                                       k, edge.first_hit));
    }
  }
  return finish(true, fmt::format("{}, {:.3f} rad", run.message, PathLength(result.path)));
}

}  // namespace pchekov
