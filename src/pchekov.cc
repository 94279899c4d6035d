#include "pchekov/pchekov.h"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "pchekov/error.h"
#include "timing.h"

namespace pchekov {
namespace {

// share of chance left to the motion between a start and goal that alone exceed chance
constexpr double kRestShare = 0.1;

bool Discrete(const PChekovSettings& s) { return s.risk.mode == RiskMode::kDiscrete; }

// the risks the chance constraint sums: waypoints (discrete) or segments (continuous)
const std::vector<double>& TestedRisks(const TrajectoryRisk& risk, const PChekovSettings& s) {
  return Discrete(s) ? risk.waypoint : risk.segment;
}

double Sum(const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0); }

void CheckSettings(const PChekovSettings& s) {
  auto fail = [](const std::string& what, double v) {
    throw Error(fmt::format("PChekov: {} {:g}", what, v));
  };
  if (!(s.chance > 0 && s.chance < 1)) fail("chance must be in (0, 1), got", s.chance);
  if (!(s.alpha >= 0 && s.alpha <= 1)) fail("alpha must be in [0, 1], got", s.alpha);
  if (!(s.eta >= 0) || !std::isfinite(s.eta)) fail("eta must be >= 0, got", s.eta);
  if (!(s.d_step > 0) || !std::isfinite(s.d_step)) fail("d_step must be > 0 (m), got", s.d_step);
  if (!(s.initial_hit_in >= 0) || !std::isfinite(s.initial_hit_in)) {
    fail("initial_hit_in must be finite and >= 0 (m), got", s.initial_hit_in);
  }
  if (s.max_iterations < 1) {
    throw Error(fmt::format("PChekov: max_iterations must be >= 1, got {}", s.max_iterations));
  }
  if (s.refinements < 0) {
    throw Error(fmt::format("PChekov: refinements must be >= 0, got {}", s.refinements));
  }
  if (s.patience < 0) {
    throw Error(fmt::format("PChekov: patience must be >= 0, got {}", s.patience));
  }
  if (s.measure == RiskMeasure::kTrajectory && s.trajectory_risk.samples == 0) {
    throw Error("PChekov: risk measure 'trajectory' needs trajectory_risk.samples > 0");
  }
  if (s.trajectory_risk.samples != 0) {
    ValidateMotionRiskSettings(s.trajectory_risk, "PChekov: trajectory_risk");
  }
  if (s.screen_samples < 0) {
    throw Error(fmt::format("PChekov: screen_samples must be >= 0, got {}", s.screen_samples));
  }
  if (!(s.screen_factor >= 1) || !std::isfinite(s.screen_factor)) {
    fail("screen_factor must be finite and >= 1, got", s.screen_factor);
  }
}

struct Assessment {
  LqgResult lqg;
  TrajectoryRisk risk;
  MotionRisk motion;  // with the trajectory measure only
};

// the whole-motion risk of the plan returned, unless settings turn it off
MotionRisk TrajectoryRiskOf(const CollisionChecker& checker, const Trajectory& trajectory,
                            const LqgResult& lqg, const PChekovSettings& s,
                            const Context& context) {
  if (s.trajectory_risk.samples == 0 || trajectory.size() < 2 || lqg.size() != trajectory.size()) {
    return {};
  }
  return EstimateMotionRisk(checker, trajectory, lqg, s.trajectory_risk, context);
}

bool ByTrajectory(const PChekovSettings& s) { return s.measure == RiskMeasure::kTrajectory; }

// the risk the measure keeps within chance: the union sum or the whole motion's upper end
double MeasuredRisk(const TrajectoryRisk& risk, const MotionRisk& motion,
                    const PChekovSettings& s) {
  return ByTrajectory(s) ? motion.upper : risk.total;
}

// that risk in a message (the union sum as "estimated risk 0.0123")
std::string RiskText(const TrajectoryRisk& risk, const MotionRisk& motion,
                     const PChekovSettings& s) {
  if (!ByTrajectory(s)) return fmt::format("estimated risk {:.4f}", risk.total);
  return fmt::format("whole-motion risk {:.4f} (upper end {:.4f})", motion.estimate,
                     motion.upper);
}

// TrajOpt queries distances up to the checker's max_query_distance: hit-in distances stop
// growing a millimetre short of what that allows
double MaxHitIn(const CollisionChecker& checker, const PChekovSettings& s) {
  return checker.settings().max_query_distance - s.chekov.trajopt.safety_distance - 1e-3;
}

Assessment Assess(const CollisionChecker& checker, const Trajectory& trajectory,
                  const NoiseModel& noise, const PChekovSettings& s, const Context& context) {
  Assessment a;
  a.lqg = ComputeLqgMp(checker.robot(), trajectory, noise, s.lqg);
  a.risk = EstimateTrajectoryRisk(checker, trajectory, a.lqg.PositionCovariances(), s.risk,
                                  context);
  return a;
}

std::string FormatRisks(const std::vector<double>& v) {
  std::string out;
  for (double x : v) out += fmt::format("{}{:.4f}", out.empty() ? "" : " ", x);
  return out;
}

}  // namespace

std::optional<RiskSettings> ScreenSettings(const PChekovSettings& s, int dof) {
  if (s.screen_samples == 0 || s.screen_samples >= SamplePoints(s.risk, dof)) return {};
  RiskSettings screen = s.risk;
  screen.estimator = RiskEstimator::kQuasiMonteCarlo;
  screen.samples = s.screen_samples;
  return screen;
}

std::string ToString(RiskMeasure measure) {
  return measure == RiskMeasure::kTrajectory ? "trajectory" : "union";
}

RiskMeasure RiskMeasureFromString(const std::string& name) {
  if (name == "union") return RiskMeasure::kUnion;
  if (name == "trajectory") return RiskMeasure::kTrajectory;
  throw Error("RiskMeasureFromString: unknown risk measure '" + name + "' (union or trajectory)");
}

std::string ToString(PChekovStatus status) {
  switch (status) {
    case PChekovStatus::kSuccess: return "success";
    case PChekovStatus::kRiskNotMet: return "risk not met";
    case PChekovStatus::kStartOrGoalTooRisky: return "start or goal too risky";
    case PChekovStatus::kPlanningFailure: return "planning failure";
  }
  return "unknown";
}

std::vector<double> ReallocateRisk(const std::vector<double>& bounds,
                                   const std::vector<double>& risks, double chance, double alpha,
                                   double eta) {
  if (bounds.size() != risks.size() || bounds.empty()) {
    throw Error(fmt::format("ReallocateRisk: {} bounds and {} risks (need equal, non-zero sizes)",
                            bounds.size(), risks.size()));
  }
  if (!(chance > 0 && chance < 1)) {
    throw Error(fmt::format("ReallocateRisk: chance must be in (0, 1), got {:g}", chance));
  }
  if (!(alpha >= 0 && alpha <= 1)) {
    throw Error(fmt::format("ReallocateRisk: alpha must be in [0, 1], got {:g}", alpha));
  }
  if (!(eta >= 0)) throw Error(fmt::format("ReallocateRisk: eta must be >= 0, got {:g}", eta));
  const size_t n = bounds.size();
  std::vector<double> out(bounds);
  double total_violation = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(bounds[i]) || !std::isfinite(risks[i]) || bounds[i] < 0 || risks[i] < 0) {
      throw Error(
          fmt::format("ReallocateRisk: entry {} has bound {:g} and risk {:g} (need finite, >= 0)",
                      i, bounds[i], risks[i]));
    }
    if (bounds[i] - risks[i] > eta) {
      out[i] = alpha * bounds[i] + (1 - alpha) * risks[i];  // inactive: shrink toward the risk
    } else if (risks[i] > bounds[i]) {
      total_violation += risks[i] - bounds[i];  // violated
    }
  }
  const double residual = chance - Sum(out);
  if (total_violation > 0) {
    for (size_t i = 0; i < n; ++i) {
      if (risks[i] > bounds[i]) out[i] += residual * (risks[i] - bounds[i]) / total_violation;
    }
  }
  return out;
}

PChekovResult EvaluatePlanRisk(const CollisionChecker& checker, const PlanResult& plan,
                               const PChekovSettings& settings, const Context& context) {
  const auto t0 = Clock::now();
  CheckSettings(settings);
  PChekovResult result;
  result.plan = plan;
  result.noise = checker.robot().noise();
  if (plan.status != PlanStatus::kSuccess) {
    result.status = PChekovStatus::kPlanningFailure;
    result.message = "deterministic Chekov: " + ToString(plan.status) + " (" + plan.message + ")";
    result.seconds = Since(t0);
    return result;
  }
  Assessment a = Assess(checker, plan.trajectory, result.noise, settings, context);
  const std::vector<double>& risks = TestedRisks(a.risk, settings);
  result.bound.assign(risks.size(), settings.chance / risks.size());
  PChekovIteration it;
  it.risk = risks;
  it.bound = result.bound;
  it.hit_in.assign(plan.trajectory.size(), 0.0);
  it.total_risk = a.risk.total;
  it.planning_seconds = plan.timings.total;
  it.risk_seconds = Since(t0);
  result.iterations.push_back(std::move(it));
  result.trajectory_risk = TrajectoryRiskOf(checker, plan.trajectory, a.lqg, settings, context);
  // a deterministic plan has no allocation to respect: the chance constraint is on the measure
  const double measured = MeasuredRisk(a.risk, result.trajectory_risk, settings);
  result.status =
      measured <= settings.chance ? PChekovStatus::kSuccess : PChekovStatus::kRiskNotMet;
  result.message =
      ByTrajectory(settings)
          ? fmt::format("{} against chance {}",
                        RiskText(a.risk, result.trajectory_risk, settings), settings.chance)
          : fmt::format("estimated {} risk {:.4f} against chance {}",
                        ToString(settings.risk.mode), a.risk.total, settings.chance);
  result.lqg = std::move(a.lqg);
  result.risk = std::move(a.risk);
  result.seconds = Since(t0);
  return result;
}

void ValidatePChekovSettings(const CollisionChecker& checker, const PChekovSettings& settings) {
  CheckSettings(settings);
  if (settings.risk.estimator == RiskEstimator::kGaussHermite && checker.obstacle_inputs() > 0) {
    throw Error("PChekov: settings.risk.estimator gh does not integrate over the scene's "
                "uncertain obstacles (pchekov:obstacle:*); use mc or qmc");
  }
  const double max_hit_in = MaxHitIn(checker, settings);
  if (settings.initial_hit_in > max_hit_in + 1e-9) {
    throw Error(
        fmt::format("PChekov: initial_hit_in {} m is beyond the largest hit-in distance "
                    "the collision checker's max_query_distance allows ({:.3f} m)",
                    settings.initial_hit_in, max_hit_in));
  }
}

PChekov::PChekov(const CollisionChecker& checker, const Roadmap& roadmap, PChekovSettings settings)
    : checker_(checker), roadmap_(roadmap), settings_(std::move(settings)) {
  ValidatePChekovSettings(checker_, settings_);
}

namespace {

// `first` must be EvaluatePlanRisk's result for this start and goal, and only with no
// initial hit-in distance
void CheckFirst(const PChekovResult* first, const Eigen::VectorXd& start,
                const Eigen::VectorXd& goal, const PChekovSettings& s) {
  if (!first) return;
  if (s.initial_hit_in > 0) {
    throw Error(
        "PChekov::Plan: `first` (deterministic Chekov's plan) cannot be the first plan "
        "with initial_hit_in > 0");
  }
  const Trajectory& tr = first->plan.trajectory;
  const bool failed = first->plan.status != PlanStatus::kSuccess && first->iterations.empty();
  const bool assessed = first->plan.status == PlanStatus::kSuccess &&
                        first->iterations.size() == 1 && tr.size() >= 2 &&
                        tr.q.front() == start && tr.q.back() == goal;
  if (!failed && !assessed) {
    throw Error("PChekov::Plan: `first` must be EvaluatePlanRisk's result for this start and goal");
  }
}

// a successful TrajOpt solve as a plan
PlanResult FromTrajOpt(TrajOptResult solved, Clock::time_point t_plan) {
  PlanResult plan;
  plan.status = PlanStatus::kSuccess;
  plan.message = "from the previous solution";
  plan.seed = "previous solution";
  plan.seeds_tried = 1;
  plan.trajopt_iterations = solved.iterations;
  plan.trajectory = std::move(solved.trajectory);
  plan.clearance = std::move(solved.clearance);
  plan.cost = solved.cost;
  plan.timings.trajopt = solved.seconds;
  plan.timings.total = Since(t_plan);
  return plan;
}

// the lowest-risk iteration so far: returned when the loop ends without meeting its bounds
struct Snapshot {
  int iteration = -1;
  PlanResult plan;
  LqgResult lqg;
  TrajectoryRisk risk;
  std::vector<double> bound;
  bool screened = false;
  MotionRisk motion;
};

// One Plan() call: Algorithm 2's loop and the state it carries between iterations.
class PlanLoop {
 public:
  PlanLoop(const CollisionChecker& checker, const Roadmap& roadmap, const PChekovSettings& s,
           const Eigen::VectorXd& start, const Eigen::VectorXd& goal, const PChekovResult* first,
           const Context& context)
      : checker_(checker),
        roadmap_(roadmap),
        s_(s),
        start_(start),
        goal_(goal),
        first_(first),
        stop_(context.stop),
        // risk estimates, once begun, finish: the deadline is tested between iterations
        risk_context_{context.threads, context.stop.WithoutDeadline()},
        // the reused first plan's time counts as already spent, its estimate's once used
        t0_(Clock::now() -
            std::chrono::duration_cast<Clock::duration>(
                std::chrono::duration<double>(first ? first->plan.timings.total : 0.0))),
        noise_(checker.robot().noise()),
        screen_(ScreenSettings(s, checker.robot().dof())),
        T_(s.chekov.trajopt.waypoints),
        n_(Discrete(s) ? T_ : T_ - 1),
        budget_(s.chance),
        max_hit_in_(MaxHitIn(checker, s)),
        hit_in_(T_, std::min(s.initial_hit_in, max_hit_in_)) {
    result_.noise = noise_;
  }

  PChekovResult Run();

 private:
  double Elapsed() const { return Since(t0_) + reused_seconds_; }
  std::string Against() const {
    return fmt::format("{} {}", too_risky_.empty() ? "chance" : "budget", budget_);
  }

  PlanResult PlanTrajectory(int iteration, const PChekovResult* reused);
  PlanResult PlanWithChekov() const;
  PChekovResult PlanningFailed(int iteration, PlanResult plan);
  Assessment AssessTrajectory(int iteration, const Trajectory& trajectory,
                              const PChekovResult* reused);
  void Allocate(double start_risk, double goal_risk);
  std::vector<double> Record(int iteration, PlanResult plan, Assessment a,
                             double planning_seconds, double risk_seconds);
  std::vector<int> ViolatedEntries(const std::vector<double>& risks) const;
  void ShareSlackEvenly(const std::vector<double>& risks);
  void RaiseHitInAndPenalize(const std::vector<int>& violated);
  bool Stalled(int iteration) const;
  Snapshot Current(int iteration) const;
  void Restore(Snapshot snapshot);
  void KeepMetPlan(int iteration, std::string message);
  void RefineHitIn();
  PChekovResult FinishWithKeptPlan(const std::string& why);
  void Settle();
  PChekovResult Finish(PChekovStatus status, std::string message);

  const CollisionChecker& checker_;
  const Roadmap& roadmap_;
  const PChekovSettings& s_;
  const Eigen::VectorXd& start_;
  const Eigen::VectorXd& goal_;
  const PChekovResult* first_;
  const Termination stop_;
  const Context risk_context_;
  const Clock::time_point t0_;
  double reused_seconds_ = 0;  // the reused first plan's estimate, once the loop uses it
  const NoiseModel noise_;
  const std::optional<RiskSettings> screen_;
  const int T_;
  const int n_;  // entries of the allocation
  PChekovResult result_;
  Snapshot best_;
  bool screened_ = false;  // result_.risk is the screen's
  // a start and goal whose own risk exceeds chance: the allocation shares out that risk plus
  // kRestShare * chance for the rest of the motion, and the result says the start or goal is
  // too risky unless a later plan (with a safer goal) meets chance after all
  double budget_;
  std::string too_risky_;
  const double max_hit_in_;
  std::vector<double> hit_in_;
  std::vector<ConfigurationPenalty> penalties_;
  // refinements: the hit-in distances of the last plan that did not meet chance, and the
  // plan that last did (kept_.iteration < 0: none yet; its hit-in distances are in its
  // iteration's log) with its message
  std::vector<double> failed_hit_in_ = std::vector<double>(T_, 0.0);
  Snapshot kept_;
  std::string kept_message_;
  int refinements_ = 0;        // made so far
  std::vector<double> bound_;  // set by the first iteration, from its start and goal risks
};

PChekovResult PlanLoop::Run() {
  for (int iteration = 0; iteration < s_.max_iterations; ++iteration) {
    if (stop_.cancelled()) throw Stopped("PChekov::Plan: cancelled");
    if (iteration > 0 && stop_.Reached()) {
      if (kept_.iteration >= 0) return FinishWithKeptPlan("time limit");
      Settle();
      return Finish(PChekovStatus::kRiskNotMet,
                    fmt::format("time limit after {} iterations; {} > {}", iteration,
                                RiskText(result_.risk, result_.trajectory_risk, s_), Against()));
    }

    // plan with Chekov (or reuse the given first plan)
    const PChekovResult* reused = iteration == 0 ? first_ : nullptr;
    const auto t_plan = Clock::now();
    PlanResult plan = PlanTrajectory(iteration, reused);
    const double planning_seconds = reused ? reused->plan.timings.total : Since(t_plan);
    if (plan.status != PlanStatus::kSuccess) return PlanningFailed(iteration, std::move(plan));

    // LQG-MP and the risk estimate; the first iteration allocates chance
    const auto t_risk = Clock::now();
    Assessment a = AssessTrajectory(iteration, plan.trajectory, reused);
    const double risk_seconds = reused && !screen_
                                    ? reused->iterations[0].risk_seconds
                                    : Since(t_risk) + (reused ? reused_seconds_ : 0.0);
    const std::vector<double> risks =
        Record(iteration, std::move(plan), std::move(a), planning_seconds, risk_seconds);

    // risk test: the chance constraint is on the measure; a union sum within budget meets
    // the union test whatever the single bounds say
    std::vector<int> violated = ViolatedEntries(risks);
    if (!violated.empty() && result_.risk.total <= budget_) {
      ShareSlackEvenly(risks);
      if (!ByTrajectory(s_)) violated.clear();
    }
    const bool met = ByTrajectory(s_) ? result_.trajectory_risk.upper <= budget_ : violated.empty();
    if (met) {
      std::string message =
          ByTrajectory(s_)
              ? fmt::format("{} <= {}", RiskText(result_.risk, result_.trajectory_risk, s_),
                            Against())
              : fmt::format("estimated {} risk {:.4f} <= {}", ToString(s_.risk.mode),
                            result_.risk.total, Against());
      if (refinements_ == s_.refinements || iteration + 1 == s_.max_iterations) {
        return Finish(PChekovStatus::kSuccess, std::move(message));
      }
      KeepMetPlan(iteration, std::move(message));
      RefineHitIn();
      continue;
    }
    failed_hit_in_ = hit_in_;
    if (kept_.iteration >= 0) {
      if (refinements_ == s_.refinements) return FinishWithKeptPlan("refinements done");
      RefineHitIn();
      continue;
    }
    if (Stalled(iteration)) {
      Settle();
      return Finish(PChekovStatus::kRiskNotMet,
                    fmt::format("no lower risk in the {} iterations after iteration {}; {} > {}",
                                s_.patience, best_.iteration + 1,
                                RiskText(result_.risk, result_.trajectory_risk, s_), Against()));
    }
    // the whole motion is too risky with every entry within its bound: the riskiest moves
    if (violated.empty()) {
      violated = {static_cast<int>(std::max_element(risks.begin(), risks.end()) - risks.begin())};
    }

    // larger hit-in distances and penalties where the risk is too high; reallocation
    RaiseHitInAndPenalize(violated);
    bound_ = ReallocateRisk(bound_, risks, budget_, s_.alpha, s_.eta);
  }
  if (kept_.iteration >= 0) return FinishWithKeptPlan("iteration limit");
  Settle();
  return Finish(PChekovStatus::kRiskNotMet,
                fmt::format("iteration limit {}; {} > {}", s_.max_iterations,
                            RiskText(result_.risk, result_.trajectory_risk, s_), Against()));
}

// the previous solution as TrajOpt's seed first, then Chekov's own seeds (or the given first
// plan); iteration 0 falls back to no hit-in distance when the initial one finds no plan
PlanResult PlanLoop::PlanTrajectory(int iteration, const PChekovResult* reused) {
  if (reused) return reused->plan;
  const auto t_plan = Clock::now();
  PlanResult plan;
  if (iteration > 0) {
    TrajOptProblem problem;
    problem.start = start_;
    problem.goal = goal_;
    problem.seed = result_.plan.trajectory.q;
    problem.hit_in = hit_in_;
    problem.penalties = penalties_;
    TrajOptResult solved = SolveTrajOpt(checker_, problem, s_.chekov.trajopt, {1, stop_});
    if (solved.status == TrajOptStatus::kSuccess) return FromTrajOpt(std::move(solved), t_plan);
  }
  plan = PlanWithChekov();
  if (iteration == 0 && s_.initial_hit_in > 0 && plan.status != PlanStatus::kSuccess) {
    spdlog::info("p-chekov: no plan with initial hit-in distance {} m ({}); planning without",
                 s_.initial_hit_in, plan.message);
    std::fill(hit_in_.begin(), hit_in_.end(), 0.0);
    plan = PlanWithChekov();
  }
  return plan;
}

// Chekov's own seeds
PlanResult PlanLoop::PlanWithChekov() const {
  return Chekov(checker_, roadmap_, s_.chekov).Plan(start_, goal_, hit_in_, penalties_, {1, stop_});
}

// no plan: a planning failure at the first iteration, the risk not met after it
PChekovResult PlanLoop::PlanningFailed(int iteration, PlanResult plan) {
  if (kept_.iteration >= 0) return FinishWithKeptPlan("re-planning failed");
  if (iteration == 0) {
    result_.plan = std::move(plan);
    return Finish(PChekovStatus::kPlanningFailure,
                  "deterministic Chekov: " + ToString(result_.plan.status) + " (" +
                      result_.plan.message + ")");
  }
  Settle();
  return Finish(PChekovStatus::kRiskNotMet,
                fmt::format("re-planning with larger hit-in distances failed at iteration {} "
                            "({}); the last plan's {} > {}",
                            iteration + 1, plan.message,
                            ByTrajectory(s_) ? RiskText(result_.risk, result_.trajectory_risk, s_)
                                             : fmt::format("estimated risk is {:.4f}",
                                                           result_.risk.total),
                            Against()));
}

// LQG-MP and the risk of a new trajectory: the screen first, the full estimate unless the
// screen rejects the trajectory; the first iteration allocates chance from its start and goal
Assessment PlanLoop::AssessTrajectory(int iteration, const Trajectory& trajectory,
                                      const PChekovResult* reused) {
  Assessment a;
  a.lqg = reused && !screen_ ? reused->lqg
                             : ComputeLqgMp(checker_.robot(), trajectory, noise_, s_.lqg);
  const std::vector<Eigen::MatrixXd> covariances = a.lqg.PositionCovariances();
  screened_ = false;
  if (screen_) {
    if (iteration == 0) {
      Allocate(WaypointRisk(checker_, trajectory.q.front(), covariances.front(), s_.risk,
                            risk_context_),
               WaypointRisk(checker_, trajectory.q.back(), covariances.back(), s_.risk,
                            risk_context_));
    }
    TrajectoryRisk quick =
        EstimateTrajectoryRisk(checker_, trajectory, covariances, *screen_, risk_context_);
    if (quick.total > s_.screen_factor * budget_) {
      a.risk = std::move(quick);
      screened_ = true;
    }
  }
  if (!screened_ && reused) {
    a.risk = reused->risk;
    reused_seconds_ = reused->seconds;
  } else if (!screened_) {
    a.risk = EstimateTrajectoryRisk(checker_, trajectory, covariances, s_.risk, risk_context_);
  }
  if (iteration == 0 && !screen_) Allocate(a.risk.waypoint.front(), a.risk.waypoint.back());
  if (ByTrajectory(s_)) {
    a.motion = reused ? reused->trajectory_risk
                      : TrajectoryRiskOf(checker_, trajectory, a.lqg, s_, risk_context_);
  }
  return a;
}

// The start and goal are fixed: their own risk cannot be planned away, so the first and last
// entries hold it on top of an even share of the rest. (An even share of all of chance would
// leave the goal's segment violated whatever the plan, and the hit-in distance next to the
// goal growing until the motion into it takes a detour.)
void PlanLoop::Allocate(double start_risk, double goal_risk) {
  const double endpoints = start_risk + goal_risk;
  double rest = s_.chance - endpoints;
  if (endpoints > s_.chance) {
    too_risky_ = fmt::format("the start and goal of the first plan alone have estimated "
                             "risk {:.4f} > chance {}", endpoints, s_.chance);
    budget_ = endpoints + kRestShare * s_.chance;
    rest = kRestShare * s_.chance;
  }
  bound_.assign(n_, rest / n_);
  bound_.front() += start_risk;
  bound_.back() += goal_risk;
}

// the assessed plan becomes the result's, logged as an iteration (and kept if the safest so
// far); returns the risks the chance constraint sums
std::vector<double> PlanLoop::Record(int iteration, PlanResult plan, Assessment a,
                                     double planning_seconds, double risk_seconds) {
  const std::vector<double> risks = TestedRisks(a.risk, s_);
  result_.plan = std::move(plan);
  result_.lqg = std::move(a.lqg);
  result_.risk = std::move(a.risk);
  result_.trajectory_risk = a.motion;
  result_.bound = bound_;
  PChekovIteration it;
  it.risk = risks;
  it.bound = bound_;
  it.hit_in = hit_in_;
  it.penalties = static_cast<int>(penalties_.size());
  it.total_risk = result_.risk.total;
  it.screened = screened_;
  it.planning_seconds = planning_seconds;
  it.risk_seconds = risk_seconds;
  result_.iterations.push_back(it);
  spdlog::debug("p-chekov iteration {}: total risk {:.4f}{}; risks {}; bounds {}", iteration + 1,
                result_.risk.total, screened_ ? " (screen)" : "", FormatRisks(risks),
                FormatRisks(bound_));
  const double measured = MeasuredRisk(result_.risk, result_.trajectory_risk, s_);
  if (best_.iteration < 0 || measured < MeasuredRisk(best_.risk, best_.motion, s_)) {
    best_ = Current(iteration);
  }
  return risks;
}

std::vector<int> PlanLoop::ViolatedEntries(const std::vector<double>& risks) const {
  std::vector<int> violated;
  for (int i = 0; i < n_; ++i) {
    if (risks[i] > bound_[i]) violated.push_back(i);
  }
  return violated;
}

// a total within budget: the final allocation gives the budget's slack evenly to every entry
void PlanLoop::ShareSlackEvenly(const std::vector<double>& risks) {
  for (int i = 0; i < n_; ++i) result_.bound[i] = risks[i] + (budget_ - result_.risk.total) / n_;
}

// hit-in distances up by d_step and penalties at the offending interior waypoints (both ends
// of a violated segment)
void PlanLoop::RaiseHitInAndPenalize(const std::vector<int>& violated) {
  std::vector<bool> offending(T_, false);
  for (int i : violated) {
    offending[i] = true;
    if (!Discrete(s_)) offending[i + 1] = true;
  }
  for (int w = 1; w + 1 < T_; ++w) {
    if (!offending[w]) continue;
    hit_in_[w] = std::min(hit_in_[w] + s_.d_step, max_hit_in_);
    penalties_.push_back({w, result_.plan.trajectory.q[w]});
  }
}

// patience used up before the last iteration: none of the last s_.patience lowered the
// lowest risk (at the last iteration the iteration limit says why the loop ends)
bool PlanLoop::Stalled(int iteration) const {
  return s_.patience > 0 && iteration + 1 < s_.max_iterations &&
         iteration - best_.iteration >= s_.patience;
}

// the result's plan and what was assessed of it, as logged at `iteration`
Snapshot PlanLoop::Current(int iteration) const {
  return {iteration, result_.plan,           result_.lqg, result_.risk, result_.bound,
          screened_, result_.trajectory_risk};
}

// a snapshot's plan and assessment back into the result
void PlanLoop::Restore(Snapshot snapshot) {
  result_.plan = std::move(snapshot.plan);
  result_.lqg = std::move(snapshot.lqg);
  result_.risk = std::move(snapshot.risk);
  result_.bound = std::move(snapshot.bound);
  result_.trajectory_risk = snapshot.motion;
  screened_ = snapshot.screened;
}

// the plan that met chance, kept while refinements look for one nearer the obstacles
void PlanLoop::KeepMetPlan(int iteration, std::string message) {
  kept_ = Current(iteration);
  kept_message_ = std::move(message);
}

// the next refinement: each interior waypoint's hit-in distance halfway between the kept
// plan's and the last failed one's, re-planned from the kept plan
void PlanLoop::RefineHitIn() {
  ++refinements_;
  const std::vector<double>& kept = result_.iterations[kept_.iteration].hit_in;
  for (int w = 1; w + 1 < T_; ++w) hit_in_[w] = 0.5 * (kept[w] + failed_hit_in_[w]);
  result_.plan = kept_.plan;
}

// the kept plan as the result (kSuccess), with why the refinements stopped
PChekovResult PlanLoop::FinishWithKeptPlan(const std::string& why) {
  const int iteration = kept_.iteration;
  Restore(std::move(kept_));
  return Finish(PChekovStatus::kSuccess,
                fmt::format("{}; the plan returned is iteration {}'s, the last that met it in "
                            "{} refinements ({})",
                            kept_message_, iteration + 1, refinements_, why));
}

// a screened result_.risk replaced by the full estimate: the plan returned carries that
void PlanLoop::Settle() {
  if (!screened_) return;
  result_.risk = EstimateTrajectoryRisk(checker_, result_.plan.trajectory,
                                        result_.lqg.PositionCovariances(), s_.risk, risk_context_);
  screened_ = false;
}

// the result: on failure the lowest-risk iteration's plan; a start or goal too risky is
// reported unless the plan returned meets chance after all
PChekovResult PlanLoop::Finish(PChekovStatus status, std::string message) {
  if (status != PChekovStatus::kSuccess && best_.iteration >= 0 &&
      best_.iteration + 1 != static_cast<int>(result_.iterations.size())) {
    Restore(std::move(best_));
    Settle();
    message += fmt::format("; the plan returned is iteration {}'s, the lowest estimated risk "
                           "({:.4f})",
                           best_.iteration + 1,
                           MeasuredRisk(result_.risk, result_.trajectory_risk, s_));
  }
  if (!too_risky_.empty()) {
    // the goal's risk depends on the trajectory: a later plan may still meet chance
    const bool met = MeasuredRisk(result_.risk, result_.trajectory_risk, s_) <= s_.chance;
    message = too_risky_ + "; " + message + (met ? "; that meets chance" : "");
    status = met ? PChekovStatus::kSuccess : PChekovStatus::kStartOrGoalTooRisky;
  }
  // the trajectory measure estimated it for every plan; the union measure only for this one
  if (!ByTrajectory(s_)) {
    result_.trajectory_risk =
        TrajectoryRiskOf(checker_, result_.plan.trajectory, result_.lqg, s_, risk_context_);
  }
  result_.status = status;
  result_.message = std::move(message);
  result_.seconds = Elapsed();
  spdlog::info("p-chekov: {} ({}) after {} iterations in {:.3f} s", ToString(status),
               result_.message, result_.iterations.size(), result_.seconds);
  return std::move(result_);
}

}  // namespace

PChekovResult PChekov::Plan(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                            const PChekovResult* first, const Context& context) const {
  CheckFirst(first, start, goal, settings_);
  return PlanLoop(checker_, roadmap_, settings_, start, goal, first, context).Run();
}

}  // namespace pchekov
