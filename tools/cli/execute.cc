// pchekov execute: run a plan many times in MuJoCo's full dynamics with noise, a Kalman filter
// and LQR feedback, and count its collisions.
#include <unistd.h>

#include <spdlog/fmt/fmt.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "commands.h"
#include "progress.h"
#include "pchekov/error.h"
#include "pchekov/execution_io.h"
#include "pchekov/executor.h"
#include "pchekov/io.h"
#include "pchekov/lqg.h"
#include "pchekov/plan_io.h"

namespace pchekov::cli {
namespace {

struct ExecuteOptions {
  std::string plan;
  std::string scene;  // empty: the plan's scene
  std::string arm;    // empty: the plan's arm
  int runs = 100;
  std::uint64_t seed = 1;
  int threads = 0;  // 0: all cores
  bool stop_at_first_collision = false;
  bool contact_forces = false;
  double chance = 0;  // 0: the plan's chance when > 0, else 0.1
  std::string out = "exec.json";
};

std::string FormatRate(const CollisionRate& r) {
  return fmt::format("{}/{} = {:.3f} [95% CI {:.3f}, {:.3f}]", r.collisions, r.runs, r.rate,
                     r.lower, r.upper);
}

int RunExecute(const ExecuteOptions& o) {
  if (o.runs < 1) throw Error(fmt::format("--runs: must be >= 1, got {}", o.runs));
  if (o.threads < 0) throw Error(fmt::format("--threads: must be >= 0, got {}", o.threads));
  if (o.chance != 0 && !(o.chance > 0 && o.chance < 1)) {
    throw Error(fmt::format("--chance: must be in (0, 1), got {:g}", o.chance));
  }
  const PlanFile plan = PlanFromJson(ReadFile(o.plan), o.plan);
  if (plan.status != "success" || plan.trajectory.size() < 2) {
    throw Error(o.plan + ": the plan has no trajectory to execute (status '" + plan.status + "'" +
                (plan.message.empty() ? "" : ": " + plan.message) + ")");
  }
  const Robot robot = LoadPlanRobot(plan, o.scene, o.arm);
  CheckPlanMatches(plan, robot, o.plan);

  // the controller and filter: LQG-MP recomputed, and the plan's own gains when it has them
  const PlanController controller = PlanExecutionController(plan, robot, o.plan);
  const NoiseModel& noise = controller.noise;
  const LqgResult& lqg = controller.lqg;
  const std::string gains = controller.plan_gains ? "plan" : "recomputed";
  if (!controller.plan_gains) {
    fmt::print(stderr,
               "note: {} has no noise model or gains; executing with the default noise model and "
               "LQG-MP gains computed here\n",
               o.plan);
  }

  ExecutionSettings settings;
  settings.runs = o.runs;
  settings.seed = o.seed;
  settings.stop_at_first_collision = o.stop_at_first_collision;
  settings.contact_forces = o.contact_forces;
  const double chance =
      o.chance > 0 ? o.chance : (plan.chance > 0 && plan.chance < 1 ? plan.chance : 0.1);

  ProgressReport progress("executing", "runs", o.runs);
  int decile = 0;  // plain lines at every tenth of the runs
  ExecutionResult result;
  {
    const QuietMujocoWarnings quiet;  // the executor records them per run
    result = Execute(robot, plan.trajectory, noise, lqg, settings, [&](int done, int total) {
      std::string line;
      if (10 * done / total > decile || done == total) {
        decile = 10 * done / total;
        line = fmt::format("execute: {}/{} runs ({:.1f} s, ETA {})", done, total,
                           progress.elapsed(), ProgressReport::Duration(progress.Eta(done)));
      }
      progress.Update(done, line);
    }, {o.threads});
  }
  const ExecutionFile file =
      MakeExecutionFile(robot, result, settings, chance, o.plan, plan.planner, gains);
  WriteFileAtomic(o.out, ExecutionToJson(file));

  int warned = 0;
  for (const ExecutionRun& r : file.runs) warned += !r.warnings.empty();
  fmt::print("executed {} ({}, {} waypoints, {:.2f} s) {} times in {:.1f} s, seed {}\n", o.plan,
             plan.planner, plan.trajectory.size(), plan.trajectory.duration(), o.runs, file.seconds,
             o.seed);
  fmt::print("  filter and controller every {:.4f} s ({} per waypoint interval)\n",
             plan.trajectory.dt / lqg.substeps, lqg.substeps);
  fmt::print("  continuous-time collisions: {}\n", FormatRate(file.continuous_collision_rate));
  fmt::print("  discrete-time collisions:   {}\n", FormatRate(file.discrete_collision_rate));
  fmt::print(
      "  chance constraint {:.3g} (satisfied when the rate is at most {:.3g}): continuous {}, "
      "discrete {}\n",
      chance, kPaperTolerance * chance, file.satisfies_continuous ? "satisfied" : "NOT satisfied",
      file.satisfies_discrete ? "satisfied" : "NOT satisfied");
  if (warned > 0) {
    fmt::print("  {} runs raised MuJoCo warnings (see 'warnings' in the runs)\n", warned);
  }
  fmt::print("wrote {}\n", o.out);
  return 0;
}

}  // namespace

void AddExecuteCommand(CLI::App& app, Run& run) {
  auto o = std::make_shared<ExecuteOptions>();
  CLI::App* cmd = app.add_subcommand(
      "execute",
      "Execute a plan --runs times in full MuJoCo dynamics with process and "
      "observation noise, a Kalman filter and LQR feedback; count continuous- and "
      "discrete-time collisions and write them as JSON");
  cmd->add_option("--plan", o->plan, "plan JSON (pchekov plan)")->required();
  cmd->add_option("--scene", o->scene,
                  "scene MJCF file or scene name (default: the plan's scene)");
  AddArmOption(*cmd, o->arm, "the plan's arm");
  cmd->add_option("--runs", o->runs, "noisy executions")->capture_default_str();
  cmd->add_option("--seed", o->seed, "batch seed (each run derives its own)")
      ->capture_default_str();
  cmd->add_option("--threads", o->threads, "worker threads (0: all cores)")->capture_default_str();
  cmd->add_flag("--stop-at-first-collision", o->stop_at_first_collision,
                "end each run at its first contact (default: run to the end, so that the "
                "discrete-time count is complete)");
  cmd->add_flag("--contact-forces", o->contact_forces,
                "simulate contact forces (default: contacts are detected at every step, and the "
                "arm passes through)");
  cmd->add_option("--chance", o->chance,
                  "chance constraint Delta for the satisfied test (default: the plan's, else 0.1)");
  cmd->add_option("--out", o->out, "output execution JSON")->capture_default_str();
  cmd->callback([&run, o] { run = [o] { return RunExecute(*o); }; });
}

}  // namespace pchekov::cli
