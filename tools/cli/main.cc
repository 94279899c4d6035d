// pchekov: chance-constrained motion planning for robot arms in MuJoCo.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>

#include "commands.h"
#include "pchekov/data.h"
#include "pchekov/error.h"
#include "pchekov/pchekov.h"
#include "pchekov/plan_io.h"
#include "pchekov/render.h"

namespace pchekov::cli {

std::string ResolveScene(const std::string& scene) {
  try {
    return FindScene(scene);
  } catch (const Error& e) {
    throw Error(std::string("--scene: ") + e.what());
  }
}

Robot LoadPlanRobot(const PlanFile& plan, const std::string& scene, const std::string& arm) {
  return Robot::Load(ResolveScene(scene.empty() ? plan.scene : scene),
                     arm.empty() ? plan.arm : arm);
}

void AddSceneOption(CLI::App& cmd, std::string& scene, std::string& arm) {
  cmd.add_option("--scene", scene,
                 "scene MJCF file, or the name of one in scenes/ (pole, container, iiwa_shelf, "
                 "...)")
      ->capture_default_str();
  AddArmOption(cmd, arm, "the scene's planning arm, or its only one");
}

void AddArmOption(CLI::App& cmd, std::string& arm, const std::string& default_text) {
  cmd.add_option("--arm", arm,
                 "the arm that plans, of those the scene declares (default: " + default_text + ")");
}

RiskOptions AddRiskOptions(CLI::App& cmd, RiskSettings& s) {
  cmd.add_option_function<std::string>(
         "--estimator", [&s](const std::string& v) { s.estimator = RiskEstimatorFromString(v); },
         "risk estimator: gh (Gauss-Hermite), mc, qmc")
      ->default_str(ToString(s.estimator))
      ->check(CLI::IsMember({"gh", "mc", "qmc"}));
  RiskOptions o;
  o.nodes = cmd.add_option("--nodes", s.nodes, "Gauss-Hermite nodes per dimension (1-20)")
                ->capture_default_str()
                ->check(CLI::Range(1, 20));
  o.samples = cmd.add_option("--samples", s.samples,
                             "MC/QMC collision checks per waypoint (0: nodes^dof)")
                  ->capture_default_str()
                  ->check(CLI::NonNegativeNumber);
  cmd.add_option_function<std::string>(
         "--mode", [&s](const std::string& v) { s.mode = RiskModeFromString(v); },
         "continuous: bound the risk of the whole motion; discrete: waypoints only (the paper)")
      ->default_str(ToString(s.mode))
      ->check(CLI::IsMember({"discrete", "continuous"}));
  cmd.add_option("--risk-seed", s.seed, "MC/QMC seed")->capture_default_str();
  return o;
}

void AddScreenOptions(CLI::App& cmd, PChekovSettings& s) {
  cmd.add_option("--screen-samples", s.screen_samples,
                 "p-Chekov's screen: QMC samples of a first, cheap risk estimate of each "
                 "trajectory, which rejects it without the full estimate when its total is above "
                 "--screen-factor times the risk budget (the chance constraint, or more when the "
                 "start and goal alone exceed it); 0: no screen")
      ->capture_default_str()
      ->check(CLI::Range(0, 1000000));
  cmd.add_option("--screen-factor", s.screen_factor,
                 "screened totals above this many times the risk budget reject a trajectory")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 1e6));
}

CLI::Option* AddRiskMeasureOptions(CLI::App& cmd, PChekovSettings& s) {
  cmd.add_option_function<std::string>(
         "--risk-measure", [&s](const std::string& v) { s.measure = RiskMeasureFromString(v); },
         "what p-Chekov keeps within --chance: union (the sum of the mode's waypoint or segment "
         "risks, the paper's test) or trajectory (the upper end of the whole motion's risk "
         "interval)")
      ->default_str(ToString(s.measure))
      ->check(CLI::IsMember({"union", "trajectory"}));
  s.trajectory_risk.samples = MotionRiskSettings{}.samples;
  return cmd.add_option("--trajectory-samples", s.trajectory_risk.samples,
                        "sampled motions of the whole-motion risk, a multiple of 16; 0: not "
                        "estimated (experiment and bench pchekov estimate it under the union "
                        "measure only when this is given)")
      ->capture_default_str()
      ->check(CLI::Range(0, 1000000));
}

void EstimateTrajectoryRiskWhenAsked(PChekovSettings& s, const CLI::Option& samples) {
  if (s.measure == RiskMeasure::kUnion && samples.count() == 0) s.trajectory_risk.samples = 0;
}

void AddNominalObstaclesOption(CLI::App& cmd, bool& nominal) {
  cmd.add_flag("--nominal-obstacles", nominal,
               "estimate risks with the scene's uncertain obstacles at their nominal poses "
               "(pchekov:obstacle:*, docs/scenes.md); executions still draw them");
}

void AddLoopOptions(CLI::App& cmd, PChekovSettings& s) {
  cmd.add_option("--initial-hit-in", s.initial_hit_in,
                 "hit-in distance of every waypoint in p-Chekov's first plan (m); 0: the first "
                 "plan is deterministic Chekov's, as in the paper")
      ->capture_default_str()
      ->check(NonNegativeFinite());
  cmd.add_option("--refinements", s.refinements,
                 "after a plan meets --chance, up to this many more plans halve each waypoint's "
                 "hit-in distance toward the last failed plan's (0 before any failed); the last "
                 "plan that meets --chance is returned; 0: the first that meets it, as in the "
                 "paper")
      ->capture_default_str()
      ->check(CLI::Range(0, 1000));
  cmd.add_option("--patience", s.patience,
                 "give up once this many iterations in a row have not lowered the lowest "
                 "estimated risk so far, returning the lowest-risk plan; 0: run up to "
                 "--max-iterations, as in the paper")
      ->capture_default_str()
      ->check(CLI::Range(0, 1000));
}

void AddSubproblemSolverOption(CLI::App& cmd, TrajOptSettings& s) {
  cmd.add_option_function<std::string>(
         "--subproblem-solver",
         [&s](const std::string& name) { s.ipopt_subproblems = name == "ipopt"; },
         "TrajOpt's convex subproblems: interior-point (built in) or ipopt (as TrajOpt "
         "specifies: the same steps within rounding, 30-40x slower)")
      ->check(CLI::IsMember({"ipopt", "interior-point"}))
      ->default_str(s.ipopt_subproblems ? "ipopt" : "interior-point");
}

void AddControlPeriodOption(CLI::App& cmd, LqgSettings& s) {
  cmd.add_option("--control-period", s.control_period,
                 "longest interval between the Kalman filter's observations and the LQR's "
                 "corrections, in LQG-MP and in execution (s): each waypoint interval is split "
                 "into that many equal control steps; 0: one per waypoint interval, as in the "
                 "paper")
      ->capture_default_str()
      ->check(NonNegativeFinite());
}

double PlanningTimeLimit(bool none, double seconds, TrajOptSettings& trajopt) {
  if (!none) return seconds;
  trajopt.time_limit = 1e9;
  return 1e9;
}

namespace {

// a finite number, above 0 (or at least 0 when zero_ok); the message names the value
CLI::Validator FiniteNumber(bool zero_ok) {
  return CLI::Validator(
      [zero_ok](std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        const bool ok =
            !text.empty() && *end == '\0' && std::isfinite(v) && (zero_ok ? v >= 0 : v > 0);
        return ok ? ""
                  : std::string("must be a ") + (zero_ok ? "non-negative" : "positive") +
                        " finite number, got '" + text + "'";
      },
      zero_ok ? "NONNEGATIVE" : "POSITIVE");
}

}  // namespace

const CLI::Validator& PositiveFinite() {
  static const CLI::Validator validator = FiniteNumber(false);
  return validator;
}

const CLI::Validator& NonNegativeFinite() {
  static const CLI::Validator validator = FiniteNumber(true);
  return validator;
}

void AddCommands(CLI::App& app, Run& run, std::string& log_level) {
  app.require_subcommand(1);
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error or off")
      ->capture_default_str()
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));
  AddCheckCommand(app, run);
  AddPlanCommand(app, run);
  AddExecuteCommand(app, run);
  AddQueriesCommand(app, run);
  AddRoadmapCommand(app, run);
  AddRenderCommand(app, run);
  AddValidateCommand(app, run);
  AddSummaryCommand(app, run);
  AddExperimentCommand(app, run);
  AddBenchCommand(app, run);
}

}  // namespace pchekov::cli

int main(int argc, char** argv) {
  CLI::App app{"pchekov: chance-constrained motion planning (p-Chekov) for robot arms in MuJoCo"};
  std::string log_level = "warn";
  pchekov::cli::Run run;
  pchekov::cli::AddCommands(app, run, log_level);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  spdlog::set_default_logger(spdlog::stderr_color_mt("pchekov"));
  spdlog::set_level(spdlog::level::from_str(log_level));
  spdlog::set_pattern("[%H:%M:%S.%e] %^%l%$ %v");
  try {
    return run ? run() : 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pchekov: error: %s\n", e.what());
    return 1;
  }
}
