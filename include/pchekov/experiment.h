// The paper's Table I experiment (Dai et al., ICRA 2019, Sec. V): many start/goal cases planned
// with deterministic Chekov and with p-Chekov, each plan executed many times in full dynamics,
// summarized beside the paper's figures. Results live in one folder that a run resumes.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "pchekov/collision.h"
#include "pchekov/evaluation.h"
#include "pchekov/pchekov.h"
#include "pchekov/queries.h"
#include "pchekov/roadmap.h"
#include "pchekov/robot.h"

namespace pchekov {

// The scenario of the paper's Table I that a scene reproduces, as it declares it
// (`<text name="pchekov:paper_scenario" data="pole|container"/>`): summaries and benchmarks
// quote that scenario's figures beside their own.
enum class PaperScenario { kNone, kPole, kContainer };
// Throws pchekov::Error naming the scene for a value other than "pole" or "container".
PaperScenario PaperScenarioOf(const Robot& robot);

struct ExperimentSettings {
  std::string scene;             // scene MJCF path
  std::string arm;               // the arm that plans; empty: the scene's planning arm
  int cases = 500;               // start/goal pairs (sampled with seed, or the first of a file)
  int runs = 100;                // noisy executions per plan
  unsigned seed = 1;             // query sampling seed; per-case execution seeds derive from it
  std::string queries_file;      // load the cases from this QueriesToJson file instead
  double tolerance = kPaperTolerance;  // 1.5: a plan satisfies the chance constraint
                                 // when its collision rate <= tolerance * chance, and a case
                                 // whose start or goal risk > tolerance * chance is filtered
  PChekovSettings pchekov;       // chance, risk settings, iterations, LQG;
                                 // pchekov.chekov is the deterministic planner of both
  double time_limit = 60;        // wall-clock limit of each planner on each case (s)
  double noise_scale = 1;        // the scene's noise model with every std times this (> 0)
  RoadmapSettings roadmap;
  std::string cache_dir;         // roadmap cache folder
  bool nominal_obstacles = false;  // plan as if the scene's uncertain obstacles were at home
                                   // (executions still draw them)
};

// The outcome of one planner on one case.
struct PlannerOutcome {
  bool ran = false;              // the planner was called
  std::string status;            // ToString(PlanStatus) of its (last) deterministic plan
  std::string pchekov_status;    // ToString(PChekovStatus) of the risk assessment
  std::string message;
  double planning_seconds = 0;   // Chekov: Plan(); p-Chekov: the whole loop
  double risk_seconds = 0;       // Chekov: EvaluatePlanRisk's risk estimate (not planning)
  int iterations = 0;            // p-Chekov iterations (1 for Chekov's assessment)
  int waypoints = 0;
  double path_length = 0;        // joint-space length of the waypoints (rad)
  double min_clearance = 0;      // minimum signed distance of the nominal waypoints (m)
  double estimated_risk = 0;     // total risk in the risk mode (the union sum)
  MotionRisk motion_risk;        // whole-motion risk of the plan (samples 0: not estimated)
  bool chance_constraint_met = false;  // estimated risk within chance (p-Chekov: every bound)
  bool executed = false;         // a trajectory existed and was executed
  std::uint64_t execution_seed = 0;
  CollisionRate continuous;      // measured over the runs
  CollisionRate discrete;
  int edge_only_runs = 0;        // runs that collided between waypoints only
  bool satisfies_continuous = false;  // continuous rate <= tolerance * chance
  bool satisfies_discrete = false;
  double execution_seconds = 0;
};

enum class CaseStatus {
  kDone,      // planned (successfully or not) and executed where a trajectory existed
  kFiltered,  // start or goal risk above tolerance * chance: p-Chekov not run, no executions
  kError,     // an exception; message says which stage
};
std::string ToString(CaseStatus status);  // "done", "filtered", "error"

// One finished case: one line of cases.jsonl.
struct CaseRecord {
  int index = 0;
  CaseStatus status = CaseStatus::kError;
  std::string message;
  Eigen::VectorXd start, goal;   // (dof) rad
  bool near_limit = false;
  double start_risk = -1;        // waypoint risks of Chekov's plan at its ends; -1 unknown
  double goal_risk = -1;
  PlannerOutcome chekov, pchekov;
  double seconds = 0;            // wall-clock time of the case
};

std::string CaseRecordToJson(const CaseRecord& record);  // one line, no newline
// Throws pchekov::Error naming `source` for malformed JSON or a missing or mistyped field.
CaseRecord CaseRecordFromJson(const std::string& line, const std::string& source);

// The execution seed of planner `planner` (0 Chekov, 1 p-Chekov) of case `index`: derived from
// the experiment seed and the case index only, never from the rank or thread that runs it.
std::uint64_t CaseExecutionSeed(std::uint64_t seed, int index, int planner);

// The experiment's scene, checker and roadmap, and the work on one case.
class Experiment {
 public:
  // Loads the scene and its roadmap (built and cached on first use). Throws pchekov::Error for
  // settings out of range (cases < 1, runs < 1, chance outside (0, 1), ...) or a bad scene.
  explicit Experiment(ExperimentSettings settings);
  ~Experiment();
  Experiment(const Experiment&) = delete;
  Experiment& operator=(const Experiment&) = delete;

  // The cases: the first settings.cases of settings.queries_file (which must hold that many),
  // or SampleQueries(checker, cases, seed). Same settings, same cases.
  std::vector<Query> MakeCases() const;

  // Everything that decides the results, as JSON (config.json): scene model hash, cases, runs,
  // seed, where the cases come from, chance, filter, planner, risk, noise, LQG and roadmap
  // settings. Threads and the cache folder are not in it.
  std::string ConfigJson() const;

  // Case `index`: deterministic Chekov, its risk (the filter: start or goal waypoint risk above
  // tolerance * chance), p-Chekov, then `runs` executions of each plan that has a
  // trajectory. Planner failures and time limits are outcomes; an exception is caught and
  // recorded as kError, except pchekov::Stopped (the context's termination reached), which
  // propagates. The result does not depend on the context's thread count.
  CaseRecord RunCase(int index, const Query& query, const Context& context = {}) const;

  const ExperimentSettings& settings() const { return settings_; }
  const Robot& robot() const;
  PaperScenario paper_scenario() const;

 private:
  struct Impl;
  ExperimentSettings settings_;
  std::unique_ptr<Impl> impl_;
};

// The results folder: config.json, queries.json, cases.jsonl (one record per finished case,
// appended and flushed), then summary.json, summary.md and the plots.
class ResultsFolder {
 public:
  // Creates `dir` (and parents) or opens it. A new folder gets config.json and queries.json
  // (from make_cases()); an existing one must hold the same config (else pchekov::Error naming
  // the folder and the fields that differ) and its queries.json is used. A folder configured
  // for fewer cases grows (its config.json and queries.json rewritten, its records kept) when
  // its cases are the first of make_cases(); fewer cases than it holds are refused. Reads
  // cases.jsonl; a last line cut short by an interruption is dropped (and rewritten without it).
  // Throws for a malformed record elsewhere, a duplicate or an out-of-range case index.
  static ResultsFolder Open(const std::string& dir, const std::string& config_json,
                            const std::function<std::vector<Query>()>& make_cases,
                            const Robot& robot);

  const std::string& dir() const { return dir_; }
  const std::vector<Query>& cases() const { return cases_; }
  // Finished records, in file order.
  const std::vector<CaseRecord>& records() const { return records_; }
  // Case indices without a record, ascending.
  std::vector<int> Pending() const;
  // Appends the record as one line and flushes it to disk. Throws when it cannot.
  void Append(const CaseRecord& record);

 private:
  std::string dir_;
  std::vector<Query> cases_;
  std::vector<CaseRecord> records_;
};

// One row of the Table I layout.
struct TableRow {
  std::string group;     // "Planning Time (s)", ...
  std::string subject;   // "deterministic Chekov", "continuous satisfied cases", ...
  std::string measure;   // "average planning time (s)", ...
  double value = 0;      // NaN when no case contributes
  double paper = 0;      // the paper's figure for the scene; NaN when none
  int n = 0;             // cases contributing
  bool percent = false;  // value and paper are fractions shown as percentages
};

// The two planners of a case, as the summary names them.
inline constexpr const char* kPlannerNames[2] = {"deterministic Chekov", "p-Chekov"};
// The outcome of planner `planner` (0 Chekov, 1 p-Chekov, as kPlannerNames) in `record`.
inline const PlannerOutcome& OutcomeOf(const CaseRecord& record, int planner) {
  return planner == 0 ? record.chekov : record.pchekov;
}

// Calibration: one planner's executed plans whose estimated total risk (the risk mode's) falls
// in [low, high] (low == high == 0: estimated at exactly 0; otherwise low < estimate <= high),
// against their measured collision rates in the same mode.
struct CalibrationBin {
  std::string planner;       // "deterministic Chekov" or "p-Chekov"
  double low = 0, high = 0;  // high may be infinite: union sums exceed 1
  int plans = 0;
  double mean_estimate = 0, mean_rate = 0;  // NaN when no plan
  int above = 0;  // plans whose measured interval lies wholly above their estimate
};

// One planner's executed plans that have a whole-motion risk (PlannerOutcome::motion_risk),
// against their measured continuous-time rates.
struct MotionRiskCheck {
  std::string planner;
  int plans = 0;
  int overlapping = 0;  // whole-motion interval and measured rate's interval overlap
  int union_below = 0;  // union sum (estimated_risk) below the whole-motion estimate
  int union_below_interval = 0;  // ... below its interval's lower end
  double mean_estimate = 0, mean_rate = 0;  // NaN when no plan
};

// The summary of a results folder.
struct ExperimentSummary {
  std::string scene;
  std::string scene_name;          // the scene's title (Robot::title())
  double chance = 0;
  double tolerance = kPaperTolerance;
  std::string risk_mode;           // p-Chekov's: "continuous" or "discrete"
  double initial_hit_in = 0;       // p-Chekov's (m): > 0, its first plan is not Chekov's
  int runs = 0;
  int cases = 0;                   // in the configuration
  int finished = 0;                // with a record
  int filtered = 0;
  int errors = 0;
  int evaluated = 0;               // done: the cases of the table
  std::vector<TableRow> table;
  // breakdown of the evaluated cases (fractions): p-Chekov continuous-satisfied with its first
  // plan (the deterministic solution, unless initial_hit_in > 0), satisfied after iterations,
  // violated but discrete- satisfied (edge collisions), violated otherwise (including no plan);
  // paper: container only
  double satisfied_deterministic = 0, satisfied_iterations = 0, failed_edge = 0,
         failed_other = 0;
  double paper_breakdown[4] = {0, 0, 0, 0};  // the same four, NaN unless the container scene
  // further figures: medians, Chekov's own satisfaction, closeness to chance, path cost
  double median_planning_chekov = 0, median_planning_pchekov = 0;
  double chekov_satisfaction = 0;          // Chekov's continuous satisfaction rate
  double satisfied_mean_rate_over_chance = 0;  // p-Chekov satisfied cases' mean rate / chance
  double path_length_ratio = 0;            // mean p-Chekov / Chekov path length (both planned)
  int pchekov_no_plan = 0;                 // evaluated cases where p-Chekov had no trajectory
  int pchekov_time_limit = 0;              // ... whose plan hit a time limit
  std::vector<CalibrationBin> calibration;  // per planner, by estimate (kCalibrationEdges)
  std::vector<MotionRiskCheck> motion_risk;  // per planner; empty when no plan has one
  std::vector<std::string> plots;          // figures written next to the summary (set by the
                                           // caller from WritePlots; listed only when written)
};

// The calibration bins' upper edges: an estimate of exactly 0, then (0, 0.01], ..., (0.3, 1],
// and above 1.
inline constexpr double kCalibrationEdges[] = {0, 0.01, 0.03, 0.1, 0.3, 1};

// The table from the records (any order) of an experiment with `settings` in the scene called
// `scene_name`, with the paper's figures of `scenario` beside it.
ExperimentSummary Summarize(const std::vector<CaseRecord>& records,
                            const ExperimentSettings& settings, PaperScenario scenario,
                            const std::string& scene_name);

std::string SummaryToJson(const ExperimentSummary& summary);
std::string SummaryToMarkdown(const ExperimentSummary& summary);

// Writes summary.json and summary.md into `dir` atomically.
void WriteSummary(const std::string& dir, const ExperimentSummary& summary);

// Writes planning_time.png, collision_rates.png, calibration.png and breakdown.png into `dir`
// with gnuplot (pngcairo), each through a temporary file renamed on success, and returns their
// names. Throws pchekov::Error when gnuplot is missing or fails (its last message line
// included).
std::vector<std::string> WritePlots(const std::string& dir, const std::vector<CaseRecord>& records,
                                    const ExperimentSummary& summary);

}  // namespace pchekov
