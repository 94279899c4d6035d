#include "pchekov/planner.h"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <chrono>

#include "pchekov/error.h"
#include "timing.h"

namespace pchekov {

std::string ToString(PlanStatus status) {
  switch (status) {
    case PlanStatus::kSuccess: return "success";
    case PlanStatus::kInvalidStart: return "invalid start";
    case PlanStatus::kInvalidGoal: return "invalid goal";
    case PlanStatus::kNoRoadmapPath: return "no roadmap path";
    case PlanStatus::kOptimizerFailure: return "optimizer failure";
    case PlanStatus::kTimeLimit: return "time limit";
  }
  return "unknown";
}

Chekov::Chekov(const CollisionChecker& checker, const Roadmap& roadmap, ChekovSettings settings)
    : checker_(checker), roadmap_(roadmap), settings_(std::move(settings)) {}

PlanResult Chekov::Plan(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                        const Context& context) const {
  return Plan(start, goal, {}, {}, context);
}

PlanResult Chekov::Plan(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                        const std::vector<double>& hit_in,
                        const std::vector<ConfigurationPenalty>& penalties,
                        const Context& context) const {
  const auto t0 = Clock::now();
  PlanResult result;
  auto finish = [&](PlanStatus status, std::string message) {
    result.status = status;
    result.message = std::move(message);
    result.timings.total = Since(t0);
    spdlog::info("chekov: {} ({}) in {:.3f} s: {} seeds, {} TrajOpt iterations", ToString(status),
                 result.message, result.timings.total, result.seeds_tried,
                 result.trajopt_iterations);
    return result;
  };

  // validation
  if (std::string why = checker_.WhyInvalid(start, "start"); !why.empty()) {
    result.timings.validation = Since(t0);
    return finish(PlanStatus::kInvalidStart, why);
  }
  if (std::string why = checker_.WhyInvalid(goal, "goal"); !why.empty()) {
    result.timings.validation = Since(t0);
    return finish(PlanStatus::kInvalidGoal, why);
  }
  result.timings.validation = Since(t0);

  // seeds: roadmap paths shortest first, then the straight line
  const auto t1 = Clock::now();
  std::vector<std::pair<std::string, Path>> seeds;
  const auto paths = roadmap_.Query(start, goal, settings_.roadmap_paths);
  for (size_t k = 0; k < paths.size(); ++k) {
    seeds.emplace_back(fmt::format("roadmap path {}", k + 1), paths[k]);
  }
  // the roadmap's first path is the straight line itself when that edge is free
  const bool straight_tried = !paths.empty() && paths.front().size() == 2;
  if (settings_.straight_line_seed && !straight_tried) {
    seeds.emplace_back("straight line", Path{start, goal});
  }
  result.timings.roadmap_query = Since(t1);

  // trajopt from each seed until one succeeds
  std::string failures;
  for (const auto& [name, seed] : seeds) {
    if (context.stop.cancelled()) throw Stopped("Chekov::Plan: cancelled");
    if (context.stop.Reached()) {
      return finish(PlanStatus::kTimeLimit, "time limit before seed '" + name + "'");
    }
    TrajOptProblem problem;
    problem.start = start;
    problem.goal = goal;
    problem.seed = seed;
    problem.hit_in = hit_in;
    problem.penalties = penalties;
    const auto t2 = Clock::now();
    TrajOptResult solved = SolveTrajOpt(checker_, problem, settings_.trajopt, context);
    result.timings.trajopt += Since(t2);
    ++result.seeds_tried;
    result.trajopt_iterations += solved.iterations;
    result.qp_iterations += solved.qp_iterations;
    result.timings.trajopt_subproblems += solved.subproblem_seconds;
    result.timings.trajopt_distances += solved.distance_seconds;
    result.timings.trajopt_edge_checks += solved.edge_check_seconds;
    if (solved.status == TrajOptStatus::kSuccess) {
      result.trajectory = std::move(solved.trajectory);
      result.clearance = std::move(solved.clearance);
      result.cost = solved.cost;
      result.seed = name;
      return finish(PlanStatus::kSuccess, "from " + name);
    }
    if (solved.status == TrajOptStatus::kInvalidInput) {
      return finish(PlanStatus::kOptimizerFailure, "TrajOpt rejected its input: " + solved.message);
    }
    failures += (failures.empty() ? "" : "; ") + name + ": " + ToString(solved.status) +
                (solved.message.empty() ? "" : " (" + solved.message + ")");
  }
  if (context.stop.Reached()) return finish(PlanStatus::kTimeLimit, failures);
  if (paths.empty() && !settings_.straight_line_seed) {
    return finish(PlanStatus::kNoRoadmapPath, "start and goal are not connected in the roadmap");
  }
  if (paths.empty()) {
    return finish(PlanStatus::kNoRoadmapPath,
                  "start and goal are not connected in the roadmap; " + failures);
  }
  return finish(PlanStatus::kOptimizerFailure, failures);
}

}  // namespace pchekov
