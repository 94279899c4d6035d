// pchekov plan: plan a motion from a start to a goal configuration.
#include <cstdio>
#include <fstream>

#include "commands.h"
#include "pchekov/collision.h"
#include "pchekov/error.h"
#include "pchekov/io.h"
#include "pchekov/plan_io.h"
#include "pchekov/planner.h"
#include "pchekov/roadmap.h"

namespace pchekov::cli {
namespace {

struct PlanOptions {
  std::string scene = "pole";
  std::string start, goal;   // empty: the home pose
  bool deterministic = false;
  std::string out = "plan.json";
  std::string cache_dir;     // empty: DefaultCacheDir()
  RoadmapSettings roadmap;
  ChekovSettings chekov;
};

int RunPlan(const PlanOptions& o) {
  if (!o.deterministic) {
    throw Error("plan: only deterministic Chekov is implemented so far; pass --deterministic");
  }
  const Robot robot = Robot::Load(ResolveScene(o.scene));
  const Eigen::VectorXd start = o.start.empty() ? robot.HomeArm() : ParseVector(o.start, "--start");
  const Eigen::VectorXd goal = ParseVector(o.goal, "--goal");
  robot.CheckConfiguration(start, "--start");
  robot.CheckConfiguration(goal, "--goal");
  const CollisionChecker checker(robot);
  const std::string cache_dir = o.cache_dir.empty() ? DefaultCacheDir() : o.cache_dir;
  const std::string cache = Roadmap::CachePath(checker, o.roadmap, cache_dir);
  if (!std::ifstream(cache).good()) {
    std::fprintf(stderr, "building the scene's roadmap (%d milestones) on first use; it is cached "
                 "in %s\n", o.roadmap.nodes, cache.c_str());
  }
  const Roadmap roadmap = Roadmap::LoadOrBuild(checker, o.roadmap, cache_dir);
  const Chekov planner(checker, roadmap, o.chekov);
  const PlanResult result = planner.Plan(start, goal);
  WriteFileAtomic(o.out, PlanToJson(MakePlanFile(robot, result)));
  if (result.status != PlanStatus::kSuccess) {
    std::printf("%s: %s (%.3f s); wrote %s\n", ToString(result.status).c_str(),
                result.message.c_str(), result.timings.total, o.out.c_str());
    return 4;
  }
  double min_clearance = 1e9;
  for (double c : result.clearance) min_clearance = std::min(min_clearance, c);
  std::printf("success %s: %d waypoints, dt %.3f s, duration %.2f s, path %.3f rad, min clearance "
              "%.3f m, planned in %.3f s (roadmap %.3f s, TrajOpt %.3f s); wrote %s\n",
              result.message.c_str(), result.trajectory.size(), result.trajectory.dt,
              result.trajectory.duration(), PathLength(result.trajectory.q), min_clearance,
              result.timings.total, result.timings.roadmap_query, result.timings.trajopt,
              o.out.c_str());
  return 0;
}

}  // namespace

void AddPlanCommand(CLI::App& app, Run& run) {
  auto o = std::make_shared<PlanOptions>();
  CLI::App* cmd = app.add_subcommand(
      "plan", "Plan a trajectory from --start to --goal and write it as JSON. Exit status: 0 "
              "planned, 4 no plan found (the file still records why), 1 error.");
  AddSceneOption(*cmd, o->scene);
  cmd->add_option("--start", o->start, "start configuration, 7 values in rad (default: home)");
  cmd->add_option("--goal", o->goal, "goal configuration, 7 values in rad")->required();
  cmd->add_flag("--deterministic", o->deterministic,
                "deterministic Chekov (roadmap + TrajOpt), no chance constraint");
  cmd->add_option("--out", o->out, "output plan JSON")->capture_default_str();
  cmd->add_option("--cache-dir", o->cache_dir,
                  "roadmap cache folder (default: $PCHEKOV_CACHE_DIR, else cache/ in the source tree)");
  cmd->add_option("--roadmap-nodes", o->roadmap.nodes, "roadmap milestones")
      ->capture_default_str()
      ->check(CLI::Range(10, 1000000));
  cmd->add_option("--waypoints", o->chekov.trajopt.waypoints, "TrajOpt waypoints T")
      ->capture_default_str()
      ->check(CLI::Range(3, 1000));
  cmd->add_option("--time-limit", o->chekov.time_limit, "planning time limit (s)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->callback([&run, o] { run = [o] { return RunPlan(*o); }; });
}

}  // namespace pchekov::cli
