// `pchekov roadmap --compare`: the roadmap grown by OMPL's PRM, LazyPRM and SPARS, each
// queried with the same random collision-free pairs.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <random>
#include <thread>
#include <utility>
#include <vector>

#include "bench_stats.h"
#include "commands.h"
#include "ompl_roadmap.h"
#include "pchekov/collision.h"
#include "pchekov/path.h"
#include "pchekov/roadmap.h"
#include "pchekov/robot.h"

namespace pchekov::cli {
namespace {

using Clock = std::chrono::steady_clock;

// uniformly random collision-free configurations within the joint limits
std::vector<Eigen::VectorXd> FreeConfigurations(const CollisionChecker& checker, int count,
                                                std::mt19937_64& rng) {
  const Robot& robot = checker.robot();
  std::vector<Eigen::VectorXd> configs;
  Eigen::VectorXd q(robot.dof());
  while (static_cast<int>(configs.size()) < count) {
    for (int i = 0; i < robot.dof(); ++i) {
      q[i] = std::uniform_real_distribution<double>(robot.lower_limits()[i],
                                                    robot.upper_limits()[i])(rng);
    }
    if (!checker.InCollision(q)) configs.push_back(q);
  }
  return configs;
}

}  // namespace

int RunRoadmapComparison(const CollisionChecker& checker, const RoadmapSettings& settings,
                         const RoadmapComparison& o) {
  using internal::RoadmapPlanner;
  std::mt19937_64 rng(settings.seed + 1000003);
  const std::vector<Eigen::VectorXd> ends = FreeConfigurations(checker, 2 * o.queries, rng);
  // the pairs whose straight segment is blocked are the ones that need the roadmap
  std::vector<bool> blocked(o.queries);
  int blocked_count = 0;
  for (int i = 0; i < o.queries; ++i) {
    blocked[i] = !checker.CheckEdge(ends[2 * i], ends[2 * i + 1], settings.edge_resolution).valid;
    blocked_count += blocked[i];
  }
  const int hardware = std::max(1u, std::thread::hardware_concurrency());
  std::printf(
      "scene %s, %d nodes requested, %d neighbors, edge resolution %.3g m, seed %u; "
      "%d random collision-free queries, %d with the straight segment blocked; %d cores\n",
      checker.robot().scene_path().c_str(), settings.nodes, settings.neighbors,
      settings.edge_resolution, settings.seed, o.queries, blocked_count, hardware);
  std::printf("%-8s %3s %6s %6s %5s %8s %8s %8s %8s %8s %9s %8s %8s %9s %8s\n", "planner", "thr",
              "nodes", "edges", "comps", "grow_s", "check_s", "total_s", "cpu_s", "samples",
              "edge_chk", "success", "blk_succ", "query_ms", "len_rad");
  std::vector<std::pair<RoadmapPlanner, int>> runs;
  for (const std::string& name : o.planners) {
    if (name == "prm") runs.push_back({RoadmapPlanner::kPrm, 1});
    if (name == "lazyprm") runs.push_back({RoadmapPlanner::kLazyPrm, 1});
    if (name == "lazyprm" && hardware > 1) runs.push_back({RoadmapPlanner::kLazyPrm, hardware});
    if (name == "spars") runs.push_back({RoadmapPlanner::kSpars, 1});
  }
  for (const auto& [planner, threads] : runs) {
    const std::clock_t cpu_start = std::clock();
    const internal::RoadmapGraph graph =
        internal::GrowRoadmap(checker, settings, planner, threads, o.spars_time_limit);
    const double cpu_seconds = static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
    const Roadmap roadmap = Roadmap::FromGraph(checker, settings, graph.milestones, graph.edges);
    int success = 0, blocked_success = 0;
    std::vector<double> query_ms, lengths;
    for (int i = 0; i < o.queries; ++i) {
      const auto start = Clock::now();
      const std::vector<Path> paths = roadmap.Query(ends[2 * i], ends[2 * i + 1], 2);
      query_ms.push_back(1e3 * SecondsSince(start));
      if (!paths.empty()) {
        ++success;
        blocked_success += blocked[i];
        lengths.push_back(PathLength(paths.front()));
      }
    }
    std::printf(
        "%-8s %3d %6d %6d %5d %8.2f %8.2f %8.2f %8.2f %8ld %9ld %7.1f%% %7.1f%% %9.2f %8.2f\n",
        internal::PlannerName(planner), graph.threads, roadmap.size(), roadmap.edge_count(),
        RoadmapComponents(roadmap), graph.grow_seconds, graph.validate_seconds,
        graph.grow_seconds + graph.validate_seconds, cpu_seconds, graph.samples, graph.edge_checks,
        100.0 * success / std::max(1, o.queries),
        100.0 * blocked_success / std::max(1, blocked_count), Median(query_ms), Median(lengths));
    std::fflush(stdout);
  }
  std::printf(
      "check_s: LazyPRM's edge checks after growing (on thr threads); cpu_s: process CPU "
      "time of the build; blk_succ: success on the blocked pairs; query_ms (2 paths) and "
      "len_rad (first path, successful queries) are medians\n");
  return 0;
}

}  // namespace pchekov::cli
