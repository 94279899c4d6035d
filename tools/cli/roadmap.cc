// pchekov roadmap: build a scene's roadmap and save it, or compare OMPL planners for building
// it (the comparison is a benchmark: tools/bench/bench_roadmap.cc).
#include "pchekov/roadmap.h"

#include <spdlog/fmt/fmt.h>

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

#include "bench_stats.h"
#include "commands.h"
#include "pchekov/collision.h"
#include "pchekov/data.h"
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
  RoadmapComparison compare;  // queries > 0: compare planners instead (tools/bench/)
};

int RunRoadmap(const RoadmapOptions& o) {
  const Robot robot = Robot::Load(ResolveScene(o.scene), o.arm);
  const CollisionChecker checker(robot);
  if (o.compare.queries > 0) return RunRoadmapComparison(checker, o.settings, o.compare);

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
  fmt::print("scene:      {}\n", robot.scene_path());
  fmt::print(
      "roadmap:    {} milestones, {} edges, {} components ({} neighbors, edge resolution "
      "{:.3g} m, seed {})\n",
      roadmap.size(), roadmap.edge_count(), RoadmapComponents(roadmap), o.settings.neighbors,
      o.settings.edge_resolution, o.settings.seed);
  fmt::print("build:      {:.2f} s (single-threaded)\n", build_seconds);
  fmt::print("saved:      {} (reloads in {:.3f} s)\n", out, load_seconds);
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
                  "cache folder (default: $PCHEKOV_CACHE_DIR, else "
                  "$XDG_CACHE_HOME/pchekov or ~/.cache/pchekov)");
  cmd->add_option("--compare", options->compare.queries,
                  "instead of saving: build with OMPL PRM, LazyPRM and SPARS and run this many "
                  "random collision-free queries on each; print a table")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--planners", options->compare.planners, "with --compare: the planners to run")
      ->delimiter(',')
      ->capture_default_str()
      ->check(CLI::IsMember({"prm", "lazyprm", "spars"}));
  cmd->add_option("--spars-time-limit", options->compare.spars_time_limit,
                  "with --compare: stop SPARS after this long (s)")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 86400.0));
  cmd->callback([&run, options] { run = [options] { return RunRoadmap(*options); }; });
}

}  // namespace pchekov::cli
