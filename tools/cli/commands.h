// Subcommands of the pchekov CLI. Each Add*Command registers a subcommand on `app` and, when it
// is chosen, sets `run` to the function that does its work (called after parsing, so that the
// main function reports every error the same way).
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace pchekov {
class Robot;
struct PlanFile;
class CollisionChecker;
struct RoadmapSettings;
struct RiskPanel;
struct ExecutionResult;
struct PChekovSettings;
struct TrajOptSettings;
struct LqgSettings;
struct RiskSettings;
}

namespace pchekov::cli {

using Run = std::function<int()>;

// Registers --log-level (into log_level) and every subcommand on app (tools/cli/main.cc).
void AddCommands(CLI::App& app, Run& run, std::string& log_level);

void AddCheckCommand(CLI::App& app, Run& run);
void AddBenchCommand(CLI::App& app, Run& run);
void AddBenchPlanCommand(CLI::App& bench, Run& run);  // bench plan (tools/bench/bench_plan.cc)
void AddBenchRiskCommand(CLI::App& bench, Run& run);  // bench risk (tools/bench/bench_risk.cc)
void AddBenchPChekovCommand(CLI::App& bench, Run& run);  // tools/bench/bench_pchekov.cc
void AddBenchRenderCommand(CLI::App& bench, Run& run);  // bench render (tools/bench/bench_render.cc)
void AddQueriesCommand(CLI::App& app, Run& run);
void AddRoadmapCommand(CLI::App& app, Run& run);
void AddPlanCommand(CLI::App& app, Run& run);
void AddExecuteCommand(CLI::App& app, Run& run);
void AddBenchExecuteCommand(CLI::App& bench, Run& run);  // bench execute (tools/bench/bench_execute.cc)
void AddRenderCommand(CLI::App& app, Run& run);
void AddValidateCommand(CLI::App& app, Run& run);
void AddSummaryCommand(CLI::App& app, Run& run);
void AddExperimentCommand(CLI::App& app, Run& run);  // tools/cli/experiment.cc

// A scene given as a path, or as the name of a scene in scenes/ ("pole" and "container" also
// find tabletop_pole.xml and tabletop_container.xml).
std::string ResolveScene(const std::string& scene);

// The robot a plan belongs to: `scene` and `arm` when given (--scene, --arm), else the plan's.
Robot LoadPlanRobot(const PlanFile& plan, const std::string& scene, const std::string& arm);

// `roadmap --compare`: OMPL's planners (prm, lazyprm, spars) grow the scene's roadmap and answer
// the same `queries` random collision-free pairs; prints a table (tools/bench/bench_roadmap.cc).
struct RoadmapComparison {
  int queries = 0;
  std::vector<std::string> planners = {"prm", "lazyprm", "spars"};
  double spars_time_limit = 300;  // (s)
};
int RunRoadmapComparison(const CollisionChecker& checker, const RoadmapSettings& settings,
                         const RoadmapComparison& comparison);

// Accepts a positive (non-negative) finite number; names the offending value otherwise.
const CLI::Validator& PositiveFinite();
const CLI::Validator& NonNegativeFinite();

// Adds --scene with its help text and the default scene, and --arm.
void AddSceneOption(CLI::App& cmd, std::string& scene, std::string& arm);
// Adds --arm: which of the scene's declared arms plans; empty means `default_text` (help).
void AddArmOption(CLI::App& cmd, std::string& arm, const std::string& default_text);

// --screen-samples and --screen-factor (plan, experiment, bench pchekov): p-Chekov's screen.
// --estimator, --nodes, --samples, --mode and --risk-seed, written into `s` (plan, experiment,
// bench pchekov). Returns the --nodes and --samples options, for presets that ask whether they
// were given.
struct RiskOptions {
  CLI::Option* nodes = nullptr;
  CLI::Option* samples = nullptr;
};
RiskOptions AddRiskOptions(CLI::App& cmd, RiskSettings& s);

void AddScreenOptions(CLI::App& cmd, PChekovSettings& s);

// --risk-measure and --trajectory-samples (plan, experiment, bench pchekov): what p-Chekov
// keeps within chance, and the size of the whole-motion risk estimate (1024 motions). Returns
// the --trajectory-samples option.
CLI::Option* AddRiskMeasureOptions(CLI::App& cmd, PChekovSettings& s);
// The experiment and the benchmark estimate the whole-motion risk when p-Chekov accepts on it,
// or when --trajectory-samples (`samples`) was given: otherwise its samples become 0.
void EstimateTrajectoryRiskWhenAsked(PChekovSettings& s, const CLI::Option& samples);

// --nominal-obstacles (plan, experiment): plan without the scene's obstacle uncertainty.
void AddNominalObstaclesOption(CLI::App& cmd, bool& nominal);

// --initial-hit-in, --refinements and --patience (plan, experiment, bench pchekov): the hit-in
// distance of p-Chekov's first plan, how many plans refine it once a plan meets chance, and
// how many iterations without a lower risk end the loop.
void AddLoopOptions(CLI::App& cmd, PChekovSettings& s);

// --subproblem-solver ipopt|interior-point (plan, experiment, bench plan, bench pchekov): what
// solves TrajOpt's convex subproblems.
void AddSubproblemSolverOption(CLI::App& cmd, TrajOptSettings& s);

// --control-period (plan, experiment, bench pchekov): how often LQG-MP's and the executor's
// filter and controller act (LqgSettings::control_period).
void AddControlPeriodOption(CLI::App& cmd, LqgSettings& s);

// --time-limit and --no-time-limit (plan, experiment): the planning time limit (s); with `none`
// 1e9 s, never reached, and TrajOpt's own per-solve limit too, so that plans do not depend on
// the machine's speed.
double PlanningTimeLimit(bool none, double seconds, TrajOptSettings& trajopt);

}  // namespace pchekov::cli
