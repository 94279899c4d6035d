// pchekov validate: the model-validation report of a plan (dynamics, observation, LQG-MP
// distributions and risk calibration against noisy executions in full dynamics).
#include <spdlog/fmt/fmt.h>

#include <cstdio>

#include "commands.h"
#include "pchekov/error.h"
#include "pchekov/io.h"
#include "pchekov/plan_io.h"
#include "pchekov/validation.h"

namespace pchekov::cli {
namespace {

struct ValidateOptions {
  std::string plan;
  std::string scene;  // empty: the plan's scene
  std::string arm;    // empty: the plan's arm
  std::string json;   // empty: no JSON output
  ValidationSettings settings;
  int threads = 0;  // executor threads; 0: all cores
};

int RunValidate(const ValidateOptions& o) {
  const PlanFile plan = PlanFromJson(ReadFile(o.plan), o.plan);
  if (plan.trajectory.size() < 2) {
    throw Error("validate: plan '" + o.plan + "' has no trajectory (status " + plan.status + ")");
  }
  const Robot robot = LoadPlanRobot(plan, o.scene, o.arm);
  CheckPlanMatches(plan, robot, o.plan);
  // old plans carry no noise model: the defaults
  const NoiseModel noise =
      plan.noise.acceleration_psd.size() == 0 ? robot.noise() : plan.noise;
  ValidationReport report =
      ValidateModels(robot, plan.trajectory, noise, plan.lqg, plan.risk, o.settings, {o.threads});
  report.plan = o.plan;
  std::fputs(ValidationToText(report).c_str(), stdout);
  if (!o.json.empty()) {
    WriteFileAtomic(o.json, ValidationToJson(report));
    fmt::print("wrote {}\n", o.json);
  }
  return 0;
}

}  // namespace

void AddValidateCommand(CLI::App& app, Run& run) {
  auto o = std::make_shared<ValidateOptions>();
  CLI::App* cmd = app.add_subcommand(
      "validate", "Validate the linearized models behind a plan's risk estimate against noisy "
                  "executions in full dynamics: dynamics, observation Jacobians, LQG-MP "
                  "covariances (Frobenius error, NEES) and waypoint risk calibration. Prints a "
                  "table; exit status 0 even when a model disagrees (the report says so), 1 on "
                  "error.");
  cmd->add_option("--plan", o->plan, "plan JSON (pchekov plan)")->required();
  cmd->add_option("--scene", o->scene, "scene MJCF file or short name (default: the plan's)");
  AddArmOption(*cmd, o->arm, "the plan's arm");
  cmd->add_option("--runs", o->settings.runs, "noisy executions")
      ->capture_default_str()
      ->check(CLI::Range(30, 10000000));
  cmd->add_option("--seed", o->settings.seed, "executor batch seed")->capture_default_str();
  cmd->add_option("--threads", o->threads, "executor threads (0: all cores)")
      ->capture_default_str()
      ->check(CLI::Range(0, 1024));
  cmd->add_option("--json", o->json, "also write the report as JSON to this file");
  cmd->callback([&run, o] { run = [o] { return RunValidate(*o); }; });
}

}  // namespace pchekov::cli
