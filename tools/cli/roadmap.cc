// pchekov roadmap: build a scene's roadmap and save it, or compare OMPL planners for building it.
#include "pchekov/roadmap.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <numeric>
#include <random>
#include <thread>
#include <utility>
#include <vector>

#include "../../src/ompl_roadmap.h"
#include "bench_stats.h"
#include "commands.h"
#include "pchekov/collision.h"
#include "pchekov/path.h"
#include "pchekov/robot.h"

namespace pchekov::cli {
namespace {

using Clock = std::chrono::steady_clock;

struct RoadmapOptions {
  std::string scene = "pole";
  std::string arm;  // empty: the scene's planning arm
  RoadmapSettings settings;
  std::string out;        // empty: the cache path under cache_dir
  std::string cache_dir;  // empty: DefaultCacheDir()
  int compare = 0;        // > 0: compare planners on this many random queries instead
  std::vector<std::string> planners = {"prm", "lazyprm", "spars"};  // with compare
  double spars_time_limit = 300;                                    // s
};

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

int Components(const Roadmap& roadmap) {
  std::vector<int> parent(roadmap.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  int components = roadmap.size();
  for (const auto& [a, b] : roadmap.edges()) {
    const int ra = find(a), rb = find(b);
    if (ra != rb) {
      parent[ra] = rb;
      --components;
    }
  }
  return components;
}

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

int RunCompare(const RoadmapOptions& o, const CollisionChecker& checker) {
  using internal::RoadmapPlanner;
  std::mt19937_64 rng(o.settings.seed + 1000003);
  const std::vector<Eigen::VectorXd> ends = FreeConfigurations(checker, 2 * o.compare, rng);
  // the pairs whose straight segment is blocked are the ones that need the roadmap
  std::vector<bool> blocked(o.compare);
  int blocked_count = 0;
  for (int i = 0; i < o.compare; ++i) {
    blocked[i] = !checker.CheckEdge(ends[2 * i], ends[2 * i + 1], o.settings.edge_resolution).valid;
    blocked_count += blocked[i];
  }
  const int hardware = std::max(1u, std::thread::hardware_concurrency());
  std::printf(
      "scene %s, %d nodes requested, %d neighbors, edge resolution %.3g m, seed %u; "
      "%d random collision-free queries, %d with the straight segment blocked; %d cores\n",
      checker.robot().scene_path().c_str(), o.settings.nodes, o.settings.neighbors,
      o.settings.edge_resolution, o.settings.seed, o.compare, blocked_count, hardware);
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
        internal::GrowRoadmap(checker, o.settings, planner, threads, o.spars_time_limit);
    const double cpu_seconds = static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
    const Roadmap roadmap = RoadmapAccess::FromGraph(checker, o.settings, graph);
    int success = 0, blocked_success = 0;
    std::vector<double> query_ms, lengths;
    for (int i = 0; i < o.compare; ++i) {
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
        Components(roadmap), graph.grow_seconds, graph.validate_seconds,
        graph.grow_seconds + graph.validate_seconds, cpu_seconds, graph.samples, graph.edge_checks,
        100.0 * success / std::max(1, o.compare),
        100.0 * blocked_success / std::max(1, blocked_count), Median(query_ms), Median(lengths));
    std::fflush(stdout);
  }
  std::printf(
      "check_s: LazyPRM's edge checks after growing (on thr threads); cpu_s: process CPU "
      "time of the build; blk_succ: success on the blocked pairs; query_ms (2 paths) and "
      "len_rad (first path, successful queries) are medians\n");
  return 0;
}

int RunRoadmap(const RoadmapOptions& o) {
  const Robot robot = Robot::Load(ResolveScene(o.scene), o.arm);
  const CollisionChecker checker(robot);
  if (o.compare > 0) return RunCompare(o, checker);

  const std::string out =
      o.out.empty() ? Roadmap::CachePath(checker, o.settings,
                                         o.cache_dir.empty() ? DefaultCacheDir() : o.cache_dir)
                    : o.out;
  const auto start = Clock::now();
  const Roadmap roadmap = Roadmap::Build(checker, o.settings);
  const double build_seconds = SecondsSince(start);
  roadmap.Save(out);
  const auto load_start = Clock::now();
  Roadmap::Load(out, checker, o.settings);
  const double load_seconds = SecondsSince(load_start);
  std::printf("scene:      %s\n", robot.scene_path().c_str());
  std::printf(
      "roadmap:    %d milestones, %d edges, %d components (%d neighbors, edge resolution "
      "%.3g m, seed %u)\n",
      roadmap.size(), roadmap.edge_count(), Components(roadmap), o.settings.neighbors,
      o.settings.edge_resolution, o.settings.seed);
  std::printf("build:      %.2f s (single-threaded)\n", build_seconds);
  std::printf("saved:      %s (reloads in %.3f s)\n", out.c_str(), load_seconds);
  return 0;
}

}  // namespace

void AddRoadmapCommand(CLI::App& app, Run& run) {
  auto options = std::make_shared<RoadmapOptions>();
  CLI::App* cmd = app.add_subcommand(
      "roadmap",
      "Build the scene's sparse roadmap (OMPL PRM) and save it (by default to the "
      "cache file that planning reuses); print its size and build time.");
  AddSceneOption(*cmd, options->scene, options->arm);
  cmd->add_option("--nodes", options->settings.nodes, "collision-free milestones to sample")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000000));
  cmd->add_option("--neighbors", options->settings.neighbors,
                  "nearest milestones each new one tries to connect to")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--edge-resolution", options->settings.edge_resolution,
                  "edge check resolution: max motion of any arm point between checks (m)")
      ->capture_default_str()
      ->check(CLI::Range(1e-4, 1.0));
  cmd->add_option("--seed", options->settings.seed, "sampling seed; same seed, same roadmap")
      ->capture_default_str();
  cmd->add_option("--out", options->out,
                  "output file (default: the cache file for this scene and these settings)");
  cmd->add_option("--cache-dir", options->cache_dir,
                  "cache folder (default: $PCHEKOV_CACHE_DIR, else cache/ in the source tree)");
  cmd->add_option("--compare", options->compare,
                  "instead of saving: build with OMPL PRM, LazyPRM and SPARS and run this many "
                  "random collision-free queries on each; print a table")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--planners", options->planners, "with --compare: the planners to run")
      ->delimiter(',')
      ->capture_default_str()
      ->check(CLI::IsMember({"prm", "lazyprm", "spars"}));
  cmd->add_option("--spars-time-limit", options->spars_time_limit,
                  "with --compare: stop SPARS after this long (s)")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 86400.0));
  cmd->callback([&run, options] { run = [options] { return RunRoadmap(*options); }; });
}

}  // namespace pchekov::cli
