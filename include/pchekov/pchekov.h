// p-Chekov (Dai et al., ICRA 2019): deterministic Chekov in a loop with LQG-MP, collision risk
// estimation and risk reallocation, until the estimated risk meets a chance constraint.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "pchekov/lqg.h"
#include "pchekov/planner.h"
#include "pchekov/risk.h"

namespace pchekov {

// What a plan's risk must keep within chance.
enum class RiskMeasure {
  kUnion,       // the sum of the risk mode's waypoint or segment risks (the paper's test)
  kTrajectory,  // the upper end of the whole-motion risk's interval (EstimateMotionRisk)
};
std::string ToString(RiskMeasure measure);                  // "union", "trajectory"
RiskMeasure RiskMeasureFromString(const std::string& name);  // throws pchekov::Error

struct PChekovSettings {
  ChekovSettings chekov;       // the deterministic planner called at every iteration
  LqgSettings lqg;
  RiskSettings risk;           // the default estimator: quasi-Monte Carlo, 512 samples
  double chance = 0.1;         // Delta: bound on the total collision risk, in (0, 1)
  double alpha = 0.7;          // Algorithm 1: inactive bounds shrink to alpha d + (1 - alpha) r
  double eta = 1e-3;           // Algorithm 1: a bound is inactive when d - r > eta
  double d_step = 0.02;        // hit-in distance increase per violation (m)
  // hit-in distance of every waypoint in the first plan (m): 0 (the paper) starts from
  // deterministic Chekov's plan; more starts from a plan that already keeps that far from the
  // obstacles, and saves the iteration that would grow it (Chekov's plan when it fails)
  double initial_hit_in = 0.04;
  int max_iterations = 10;     // planning iterations (Algorithm 2)
  // The loop gives up (kRiskNotMet, the lowest-risk plan returned) once this many iterations
  // in a row have not lowered the lowest risk so far (docs/algorithms.md: in the tabletop
  // scenes' runs it ends only loops that 10 iterations do not bring within chance either).
  // 0: up to max_iterations (the paper's loop).
  int patience = 6;
  // After a plan meets chance, up to this many more plans (within max_iterations) halve each
  // waypoint's hit-in distance toward that of the last plan that did not meet it (0 when none
  // failed); the last plan that meets chance is returned. 0: the first that meets it (the paper).
  int refinements = 0;
  // The screen: each new trajectory is first estimated with this many QMC samples (risk's
  // seed and mode); a screened total above screen_factor times the budget rejects it without
  // the full estimate, and the screen's risks drive the reallocation. Acceptance, the start's
  // and goal's risks and the risk of the plan returned always come from the full estimate
  // (settings.risk). 0, or a full estimate no dearer than the screen: no screen. Off by
  // default: with the initial hit-in distance most first plans pass, and the screen would
  // only add its own cost.
  int screen_samples = 0;
  double screen_factor = 2.0;  // >= 1
  // the returned plan's whole-motion risk (EstimateMotionRisk on risk's threads, its time in
  // the result's), reported beside the segment risks, which keep guiding the allocation. Off
  // (samples 0) unless asked for: it costs about as much again as the segment estimate, and
  // the loop does not need it. `pchekov plan` asks for MotionRiskSettings' 1024 samples.
  MotionRiskSettings trajectory_risk = {RiskEstimator::kQuasiMonteCarlo, 0};
  // kTrajectory accepts a plan on trajectory_risk (which must then have samples), estimated for
  // every new plan; the segment or waypoint risks still guide the allocation
  RiskMeasure measure = RiskMeasure::kUnion;
};

// The screen's risk settings (settings.risk with QMC and screen_samples), or nullopt when the
// screen is off or would cost as many collision checks as the full estimate.
std::optional<RiskSettings> ScreenSettings(const PChekovSettings& settings, int dof);

// Risk reallocation (Algorithm 1). bounds and risks have one entry per waypoint (discrete
// mode) or per segment (continuous mode); returns the new bounds, which sum to chance. Inactive
// entries (bound - risk > eta) shrink to alpha bound + (1 - alpha) risk; active and violated
// entries keep their bound; the residual goes to violated entries in proportion to their
// excess (risk - bound). Throws pchekov::Error for mismatched sizes or parameters out of range.
std::vector<double> ReallocateRisk(const std::vector<double>& bounds,
                                   const std::vector<double>& risks, double chance,
                                   double alpha, double eta);

// One planning iteration of the loop, as logged in the result and the plan file.
struct PChekovIteration {
  std::vector<double> risk;     // per waypoint (discrete) or segment (continuous)
  std::vector<double> bound;    // allocation the risk was tested against
  std::vector<double> hit_in;   // (T) hit-in distances TrajOpt used (m)
  int penalties = 0;            // size of the penalty list TrajOpt used
  double total_risk = 0;
  bool screened = false;        // risk is the screen's (the full estimate was not needed)
  double planning_seconds = 0;  // Chekov
  double risk_seconds = 0;      // LQG-MP and risk estimation
};

enum class PChekovStatus {
  kSuccess,            // the estimated total risk is within chance (and so every final bound)
  kRiskNotMet,         // a plan exists but the iteration limit or the deadline came first
  kStartOrGoalTooRisky,  // the start's and goal's own risks sum to more than chance
  kPlanningFailure,    // deterministic Chekov failed (see the plan status)
};
std::string ToString(PChekovStatus status);

struct PChekovResult {
  PChekovStatus status = PChekovStatus::kPlanningFailure;
  std::string message;
  PlanResult plan;             // the chosen deterministic plan (trajectory, timings, ...): the
                               // last one, or on failure the lowest-risk one
  NoiseModel noise;            // the noise model assumed: the robot's (Robot::noise())
  LqgResult lqg;               // LQG-MP along plan.trajectory
  TrajectoryRisk risk;         // its risks
  MotionRisk trajectory_risk;  // its whole-motion risk (samples 0: not estimated)
  std::vector<double> bound;   // the final allocation (same indexing as iterations' risk)
  std::vector<PChekovIteration> iterations;
  double seconds = 0;          // total wall-clock time
};

// LQG-MP and the risk estimate of a deterministic plan against a uniform allocation of
// settings.chance: a PChekovResult with one iteration (status kSuccess when its total risk is
// within chance, kRiskNotMet otherwise, kPlanningFailure when the plan failed). Lets a
// deterministic plan be saved and executed with the same uncertainty fields as p-Chekov's.
PChekovResult EvaluatePlanRisk(const CollisionChecker& checker, const PlanResult& plan,
                               const PChekovSettings& settings, const Context& context = {});

// Throws pchekov::Error naming the first invalid setting: what PChekov's constructor checks, for
// callers that refuse bad settings before expensive work such as building a roadmap.
void ValidatePChekovSettings(const CollisionChecker& checker, const PChekovSettings& settings);

class PChekov {
 public:
  // The checker and roadmap must outlive the planner. Throws pchekov::Error for invalid
  // settings (ValidatePChekovSettings: chance outside (0, 1), a bad noise model, an
  // initial_hit_in that is negative or beyond the largest hit-in distance the checker's
  // max_query_distance allows, ...).
  PChekov(const CollisionChecker& checker, const Roadmap& roadmap, PChekovSettings settings = {});

  // Algorithm 2: plans with Chekov, runs LQG-MP and the risk estimate on the trajectory, and
  // allocates chance: the first and last entries get the first plan's start and goal risks
  // (waypoints 0 and T - 1, which no plan can change) on top of an even share of the rest. While a
  // risk exceeds its bound and the total exceeds chance (a total within chance meets the chance
  // constraint whatever the single bounds say; the final allocation then shares its slack evenly),
  // raises the hit-in distance of the offending waypoints by d_step (up to 1 mm short of what the
  // checker's max_query_distance allows), adds their configurations to the penalty list,
  // reallocates (Algorithm 1) and re-plans (TrajOpt from the previous solution first, which keeps
  // the waypoint numbering that hit-in distances and penalties refer to; Chekov's seeds when that
  // fails). When the loop ends without meeting its bounds (kRiskNotMet), the result holds the
  // iteration with the lowest estimated total risk, and its message says so. A start and goal whose
  // own risks sum to more than chance cannot meet it: the loop then allocates that sum plus a tenth
  // of chance (the rest of the motion's share) and runs as usual, and the result is
  // kStartOrGoalTooRisky, with the best plan it found. Thread-safe.
  //
  // The context's deadline is tested before each iteration after the first (a risk estimate,
  // once begun, finishes) and within TrajOpt; a cancelled context throws pchekov::Stopped. Its
  // threads run the risk estimates.
  //
  // Each new trajectory goes through the screen first (settings.screen_samples): an iteration
  // the screen rejects is logged with the screen's risks and `screened`; the plan returned always
  // carries the full estimate of its risk.
  //
  // With settings.initial_hit_in > 0 the first plan is Chekov's with that hit-in distance at
  // every waypoint; if it fails, Chekov's own plan (no hit-in distance) is the first.
  //
  // With settings.refinements > 0 a plan that meets chance is kept and the loop goes on with
  // hit-in distances halfway between its own and those of the last plan that failed (0 before
  // any failed), re-planning from the kept plan; a refined plan that meets chance is kept in
  // its place, one that does not becomes the new "failed" end. The loop returns the kept plan
  // (kSuccess) when the refinements or max_iterations run out, the deadline passes or
  // re-planning fails.
  //
  // Before a plan meets chance, the loop stops early when settings.patience iterations in a
  // row have not lowered the lowest risk so far (in the risk measure), and returns that plan.
  //
  // `first`, when given, is EvaluatePlanRisk's assessment of deterministic Chekov's plan for the
  // same start and goal with these settings: its plan is the loop's first, not planned again, and
  // its full estimate is used where the screen lets the plan through; the time of what is used
  // counts in the result's. Only with initial_hit_in 0 (pchekov::Error otherwise).
  PChekovResult Plan(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                     const PChekovResult* first = nullptr, const Context& context = {}) const;

  const PChekovSettings& settings() const { return settings_; }

 private:
  const CollisionChecker& checker_;
  const Roadmap& roadmap_;
  PChekovSettings settings_;
};

}  // namespace pchekov
