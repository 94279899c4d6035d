// pchekov plan: plan a motion from a start to a goal configuration.
#include <spdlog/fmt/fmt.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "commands.h"
#include "pchekov/data.h"
#include "pchekov/collision.h"
#include "pchekov/error.h"
#include "pchekov/io.h"
#include "pchekov/pchekov.h"
#include "pchekov/plan_io.h"
#include "pchekov/planner.h"
#include "pchekov/roadmap.h"

namespace pchekov::cli {
namespace {

struct PlanOptions {
  std::string scene = "pole";
  std::string arm;  // empty: the scene's planning arm
  std::string start, goal;   // empty: the home pose
  bool deterministic = false;
  std::string out = "plan.json";
  std::string cache_dir;     // empty: DefaultCacheDir()
  RoadmapSettings roadmap;
  PChekovSettings pchekov;
  double noise_scale = 1;  // multiplies every noise std of the default model
  double time_limit = 60;  // (s)
  bool no_time_limit = false;
  int threads = 0;         // risk estimation threads; 0: all cores
  bool nominal_obstacles = false;  // plan as if the scene's uncertain obstacles were at home
};

void PrintRisk(const PChekovResult& r, const PChekovSettings& s) {
  fmt::print(
      "risk ({}, {}): estimated total {:.4f} against chance {:.3f}: {}; {} iteration{}, "
      "{:.3f} s in all\n",
      ToString(s.risk.mode), ToString(s.risk.estimator), r.risk.total, s.chance,
      r.status == PChekovStatus::kSuccess ? "met" : "NOT met", r.iterations.size(),
      r.iterations.size() == 1 ? "" : "s", r.seconds);
  const MotionRisk& m = r.trajectory_risk;
  if (m.samples > 0) {
    fmt::print(
        "whole-motion risk ({} samples): {:.4f}, {:g}% interval [{:.4f}, {:.4f}], {:.3f} s\n",
        m.samples, m.estimate, 100 * m.confidence, m.lower, m.upper, m.seconds);
  }
}

int RunPlan(PlanOptions o) {
  const double time_limit =
      PlanningTimeLimit(o.no_time_limit, o.time_limit, o.pchekov.chekov.trajopt);
  Robot robot = Robot::Load(ResolveScene(o.scene), o.arm);
  robot.set_noise(robot.noise().Scaled(o.noise_scale));
  const Eigen::VectorXd start = o.start.empty() ? robot.HomeArm() : ParseVector(o.start, "--start");
  const Eigen::VectorXd goal = ParseVector(o.goal, "--goal");
  robot.CheckConfiguration(start, "--start");
  robot.CheckConfiguration(goal, "--goal");
  CollisionSettings collision;
  collision.obstacle_uncertainty = !o.nominal_obstacles;
  const CollisionChecker checker(robot, collision);
  ValidatePChekovSettings(checker, o.pchekov);
  const std::string cache_dir = o.cache_dir.empty() ? DefaultCacheDir() : o.cache_dir;
  const std::string cache = Roadmap::CachePath(checker, o.roadmap, cache_dir);
  if (!std::ifstream(cache).good()) {
    fmt::print(stderr,
               "building the scene's roadmap ({} milestones) on first use; it is cached in {}\n",
               o.roadmap.nodes, cache);
  }
  const Roadmap roadmap = Roadmap::LoadOrBuild(checker, o.roadmap, cache_dir);
  const Context context{o.threads, Termination::After(time_limit)};
  PChekovResult assessed;
  if (o.deterministic) {
    const Chekov planner(checker, roadmap, o.pchekov.chekov);
    assessed = EvaluatePlanRisk(checker, planner.Plan(start, goal, context), o.pchekov, context);
  } else {
    assessed = PChekov(checker, roadmap, o.pchekov).Plan(start, goal, nullptr, context);
  }
  const PlanResult& result = assessed.plan;
  WriteFileAtomic(o.out, PlanToJson(MakePlanFile(robot, assessed, o.pchekov,
                                                 o.deterministic ? "chekov" : "p-chekov")));
  if (result.status != PlanStatus::kSuccess) {
    fmt::print("{}: {} ({:.3f} s); wrote {}\n", ToString(result.status), result.message,
               result.timings.total, o.out);
    return 4;
  }
  double min_clearance = 1e9;
  for (double c : result.clearance) min_clearance = std::min(min_clearance, c);
  fmt::print(
      "success {}: {} waypoints, dt {:.3f} s, duration {:.2f} s, path {:.3f} rad, min clearance "
      "{:.3f} m, planned in {:.3f} s (roadmap {:.3f} s, TrajOpt {:.3f} s); wrote {}\n",
      result.message, result.trajectory.size(), result.trajectory.dt, result.trajectory.duration(),
      PathLength(result.trajectory.q), min_clearance, result.timings.total,
      result.timings.roadmap_query, result.timings.trajopt, o.out);
  PrintRisk(assessed, o.pchekov);
  if (!o.deterministic && assessed.status != PChekovStatus::kSuccess) {
    fmt::print("{}: {}\n", ToString(assessed.status), assessed.message);
    return 5;
  }
  return 0;
}

}  // namespace

void AddPlanCommand(CLI::App& app, Run& run) {
  auto o = std::make_shared<PlanOptions>();
  CLI::App* cmd = app.add_subcommand(
      "plan", "Plan a trajectory from --start to --goal with p-Chekov (or deterministic Chekov) "
              "and write it as JSON with its noise model, covariances and risks. Exit status: 0 "
              "planned (p-Chekov: estimated risk within --chance), 4 no plan found, 5 p-Chekov "
              "plan whose estimated risk exceeds --chance (the file still records why), 1 error.");
  AddSceneOption(*cmd, o->scene, o->arm);
  cmd->add_option("--start", o->start, "start configuration: one value per planning joint, in rad (default: home)");
  cmd->add_option("--goal", o->goal, "goal configuration: one value per planning joint, in rad")->required();
  AddNominalObstaclesOption(*cmd, o->nominal_obstacles);
  cmd->add_flag("--deterministic", o->deterministic,
                "deterministic Chekov (roadmap + TrajOpt); its risk is still estimated and saved");
  cmd->add_option("--chance", o->pchekov.chance, "chance constraint Delta on the total collision risk")
      ->capture_default_str();
  AddRiskOptions(*cmd, o->pchekov.risk);
  cmd->add_option("--noise-scale", o->noise_scale,
                  "multiplies every std of the default noise model (docs/algorithms.md)")
      ->capture_default_str()
      ->check(PositiveFinite());
  cmd->add_option("--max-iterations", o->pchekov.max_iterations, "p-Chekov iterations")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--d-step", o->pchekov.d_step, "hit-in distance increase per violation (m)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  AddScreenOptions(*cmd, o->pchekov);
  AddLoopOptions(*cmd, o->pchekov);
  AddSubproblemSolverOption(*cmd, o->pchekov.chekov.trajopt);
  AddControlPeriodOption(*cmd, o->pchekov.lqg);
  AddRiskMeasureOptions(*cmd, o->pchekov);
  cmd->add_option("--threads", o->threads, "risk estimation threads (0: all cores)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--out", o->out, "output plan JSON")->capture_default_str();
  cmd->add_option("--cache-dir", o->cache_dir,
                  "roadmap cache folder (default: $PCHEKOV_CACHE_DIR, else "
                  "$XDG_CACHE_HOME/pchekov or ~/.cache/pchekov)");
  cmd->add_option("--roadmap-nodes", o->roadmap.nodes, "roadmap milestones")
      ->capture_default_str()
      ->check(CLI::Range(10, 1000000));
  cmd->add_option("--waypoints", o->pchekov.chekov.trajopt.waypoints, "TrajOpt waypoints T")
      ->capture_default_str()
      ->check(CLI::Range(3, 1000));
  cmd->add_option("--time-limit", o->time_limit,
                  "planning time limit (s); each TrajOpt solve also stops after its own " +
                      fmt::format("{:g} s", TrajOptSettings{}.time_limit))
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--no-time-limit", o->no_time_limit,
                "no wall-clock limit in planning (TrajOpt's included), so that the plan does not "
                "depend on the machine's speed or load")
      ->excludes("--time-limit");
  cmd->callback([&run, o] { run = [o] { return RunPlan(*o); }; });
}

}  // namespace pchekov::cli
