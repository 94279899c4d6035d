#include "pchekov/pchekov.h"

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

// settings.noise, or the robot's declared noise model when its vectors are empty
NoiseModel ResolvedNoise(const PChekovSettings& s, const Robot& robot) {
  const NoiseModel& n = s.noise;
  const bool empty = n.initial_position_std.size() == 0 && n.initial_velocity_std.size() == 0 &&
                     n.acceleration_psd.size() == 0;
  return empty ? robot.noise() : n;
}

void CheckSettings(const PChekovSettings& s, const Robot& robot) {
  auto fail = [](const std::string& what, double v) {
    throw Error("PChekov: " + what + " " + std::to_string(v));
  };
  if (!(s.chance > 0 && s.chance < 1)) fail("chance must be in (0, 1), got", s.chance);
  if (!(s.alpha >= 0 && s.alpha <= 1)) fail("alpha must be in [0, 1], got", s.alpha);
  if (!(s.eta >= 0) || !std::isfinite(s.eta)) fail("eta must be >= 0, got", s.eta);
  if (!(s.d_step > 0) || !std::isfinite(s.d_step)) fail("d_step must be > 0 (m), got", s.d_step);
  if (!(s.initial_hit_in >= 0) || !std::isfinite(s.initial_hit_in)) {
    fail("initial_hit_in must be finite and >= 0 (m), got", s.initial_hit_in);
  }
  if (s.max_iterations < 1) fail("max_iterations must be >= 1, got", s.max_iterations);
  if (!(s.time_limit > 0)) fail("time_limit must be > 0 (s), got", s.time_limit);
  if (s.screen_samples < 0) fail("screen_samples must be >= 0, got", s.screen_samples);
  if (!(s.screen_factor >= 1) || !std::isfinite(s.screen_factor)) {
    fail("screen_factor must be finite and >= 1, got", s.screen_factor);
  }
  ResolvedNoise(s, robot).Validate(robot.dof());
}

struct Assessment {
  LqgResult lqg;
  TrajectoryRisk risk;
};

// TrajOpt queries distances up to the checker's max_query_distance: hit-in distances stop
// growing a millimetre short of what that allows
double MaxHitIn(const CollisionChecker& checker, const PChekovSettings& s) {
  return checker.settings().max_query_distance - s.chekov.trajopt.safety_distance - 1e-3;
}

Assessment Assess(const CollisionChecker& checker, const Trajectory& trajectory,
                  const NoiseModel& noise, const PChekovSettings& s) {
  Assessment a;
  a.lqg = ComputeLqgMp(checker.robot(), trajectory, noise, s.lqg);
  a.risk = EstimateTrajectoryRisk(checker, trajectory, a.lqg.PositionCovariances(), s.risk);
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
    throw Error("ReallocateRisk: " + std::to_string(bounds.size()) + " bounds and " +
                std::to_string(risks.size()) + " risks (need equal, non-zero sizes)");
  }
  if (!(chance > 0 && chance < 1)) {
    throw Error("ReallocateRisk: chance must be in (0, 1), got " + std::to_string(chance));
  }
  if (!(alpha >= 0 && alpha <= 1)) {
    throw Error("ReallocateRisk: alpha must be in [0, 1], got " + std::to_string(alpha));
  }
  if (!(eta >= 0)) throw Error("ReallocateRisk: eta must be >= 0, got " + std::to_string(eta));
  const size_t n = bounds.size();
  std::vector<double> out(bounds);
  double total_violation = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(bounds[i]) || !std::isfinite(risks[i]) || bounds[i] < 0 || risks[i] < 0) {
      throw Error("ReallocateRisk: entry " + std::to_string(i) + " has bound " +
                  std::to_string(bounds[i]) + " and risk " + std::to_string(risks[i]) +
                  " (need finite, >= 0)");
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
                               const PChekovSettings& settings) {
  const auto t0 = Clock::now();
  CheckSettings(settings, checker.robot());
  PChekovResult result;
  result.plan = plan;
  result.noise = ResolvedNoise(settings, checker.robot());
  if (plan.status != PlanStatus::kSuccess) {
    result.status = PChekovStatus::kPlanningFailure;
    result.message = "deterministic Chekov: " + ToString(plan.status) + " (" + plan.message + ")";
    result.seconds = Since(t0);
    return result;
  }
  Assessment a = Assess(checker, plan.trajectory, result.noise, settings);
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
  // a deterministic plan has no allocation to respect: the chance constraint is on the sum
  result.status =
      a.risk.total <= settings.chance ? PChekovStatus::kSuccess : PChekovStatus::kRiskNotMet;
  result.message = fmt::format("estimated {} risk {:.4f} against chance {}",
                               ToString(settings.risk.mode), a.risk.total, settings.chance);
  result.lqg = std::move(a.lqg);
  result.risk = std::move(a.risk);
  result.seconds = Since(t0);
  return result;
}

void ValidatePChekovSettings(const CollisionChecker& checker, const PChekovSettings& settings) {
  CheckSettings(settings, checker.robot());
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

PChekovResult PChekov::Plan(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                            const PChekovResult* first) const {
  if (first && settings_.initial_hit_in > 0) {
    throw Error(
        "PChekov::Plan: `first` (deterministic Chekov's plan) cannot be the first plan "
        "with initial_hit_in > 0");
  }
  if (first) {
    const Trajectory& tr = first->plan.trajectory;
    const bool failed = first->plan.status != PlanStatus::kSuccess && first->iterations.empty();
    const bool assessed = first->plan.status == PlanStatus::kSuccess &&
                          first->iterations.size() == 1 && tr.size() >= 2 &&
                          tr.q.front() == start && tr.q.back() == goal;
    if (!failed && !assessed) {
      throw Error("PChekov::Plan: `first` must be EvaluatePlanRisk's result for this start and goal");
    }
  }
  // the reused first plan's time counts as already spent, its estimate's once the loop uses it
  const auto t0 =
      Clock::now() - std::chrono::duration_cast<Clock::duration>(
                         std::chrono::duration<double>(first ? first->plan.timings.total : 0.0));
  double reused_seconds = 0;
  auto elapsed = [&] { return Since(t0) + reused_seconds; };
  const PChekovSettings& s = settings_;
  const NoiseModel noise = ResolvedNoise(s, checker_.robot());
  const std::optional<RiskSettings> screen = ScreenSettings(s, checker_.robot().dof());
  const int T = s.chekov.trajopt.waypoints;
  PChekovResult result;
  result.noise = noise;
  // the lowest-risk iteration so far: returned when the loop ends without meeting its bounds
  struct Snapshot {
    int iteration = -1;
    PlanResult plan;
    LqgResult lqg;
    TrajectoryRisk risk;
    std::vector<double> bound;
    bool screened = false;
  } best;
  bool screened = false;  // result.risk is the screen's
  // a start and goal whose own risk exceeds chance: the allocation shares out that risk plus
  // kRestShare * chance for the rest of the motion, and the result says the start or goal is
  // too risky unless a later plan (with a safer goal) meets chance after all
  double budget = s.chance;
  std::string too_risky;
  auto against = [&] {
    return fmt::format("{} {}", too_risky.empty() ? "chance" : "budget", budget);
  };
  // a screened result.risk replaced by the full estimate: the plan returned carries that
  auto settle = [&] {
    if (!screened) return;
    result.risk = EstimateTrajectoryRisk(checker_, result.plan.trajectory,
                                         result.lqg.PositionCovariances(), s.risk);
    screened = false;
  };
  auto finish = [&](PChekovStatus status, std::string message) {
    if (status != PChekovStatus::kSuccess && best.iteration >= 0 &&
        best.iteration + 1 != static_cast<int>(result.iterations.size())) {
      result.plan = std::move(best.plan);
      result.lqg = std::move(best.lqg);
      result.risk = std::move(best.risk);
      result.bound = std::move(best.bound);
      screened = best.screened;
      settle();
      message += fmt::format("; the plan returned is iteration {}'s, the lowest estimated risk "
                             "({:.4f})", best.iteration + 1, result.risk.total);
    }
    if (!too_risky.empty()) {
      // the goal's risk depends on the trajectory: a later plan may still meet chance
      const bool met = result.risk.total <= s.chance;
      message = too_risky + "; " + message + (met ? "; that meets chance" : "");
      status = met ? PChekovStatus::kSuccess : PChekovStatus::kStartOrGoalTooRisky;
    }
    result.status = status;
    result.message = std::move(message);
    result.seconds = elapsed();
    spdlog::info("p-chekov: {} ({}) after {} iterations in {:.3f} s", ToString(status),
                 result.message, result.iterations.size(), result.seconds);
    return std::move(result);
  };

  const double max_hit_in = MaxHitIn(checker_, s);
  std::vector<double> hit_in(T, std::min(s.initial_hit_in, max_hit_in));
  std::vector<ConfigurationPenalty> penalties;
  const int n = Discrete(s) ? T : T - 1;  // entries of the allocation
  std::vector<double> bound;  // set by the first iteration, from its start and goal risks

  for (int iteration = 0; iteration < s.max_iterations; ++iteration) {
    const double left = s.time_limit - elapsed();
    if (left <= 0 && iteration > 0) {
      settle();
      return finish(PChekovStatus::kRiskNotMet,
                    fmt::format("time limit after {} iterations; estimated risk {:.4f} > {}",
                                iteration, result.risk.total, against()));
    }

    // plan: the previous solution as the seed first, then Chekov's own seeds (or the given
    // first iteration)
    const PChekovResult* reused = iteration == 0 ? first : nullptr;
    const auto t_plan = Clock::now();
    PlanResult plan;
    if (reused) {
      plan = reused->plan;
    } else if (iteration > 0) {
      TrajOptProblem problem;
      problem.start = start;
      problem.goal = goal;
      problem.seed = result.plan.trajectory.q;
      problem.hit_in = hit_in;
      problem.penalties = penalties;
      TrajOptSettings trajopt = s.chekov.trajopt;
      trajopt.time_limit = std::min(trajopt.time_limit, std::max(left, 0.1));
      TrajOptResult solved = SolveTrajOpt(checker_, problem, trajopt);
      if (solved.status == TrajOptStatus::kSuccess) {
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
      }
    }
    if (plan.status != PlanStatus::kSuccess && !reused) {
      // Chekov's own seeds, within `seconds` (at least 0.1 s) and its own limit
      auto plan_with_chekov = [&](double seconds) {
        ChekovSettings chekov_settings = s.chekov;
        chekov_settings.time_limit = std::min(chekov_settings.time_limit, std::max(seconds, 0.1));
        return Chekov(checker_, roadmap_, chekov_settings).Plan(start, goal, hit_in, penalties);
      };
      plan = plan_with_chekov(left);
      if (iteration == 0 && s.initial_hit_in > 0 && plan.status != PlanStatus::kSuccess) {
        spdlog::info("p-chekov: no plan with initial hit-in distance {} m ({}); planning without",
                     s.initial_hit_in, plan.message);
        std::fill(hit_in.begin(), hit_in.end(), 0.0);
        plan = plan_with_chekov(s.time_limit - elapsed());
      }
    }
    const double planning_seconds = reused ? reused->plan.timings.total : Since(t_plan);
    if (plan.status != PlanStatus::kSuccess) {
      if (iteration == 0) {
        result.plan = std::move(plan);
        return finish(PChekovStatus::kPlanningFailure,
                      "deterministic Chekov: " + ToString(result.plan.status) + " (" +
                          result.plan.message + ")");
      }
      settle();
      return finish(PChekovStatus::kRiskNotMet,
                    fmt::format("re-planning with larger hit-in distances failed at iteration {} "
                                "({}); the last plan's estimated risk is {:.4f} > {}",
                                iteration + 1, plan.message, result.risk.total, against()));
    }

    // LQG-MP and the risk of the new trajectory: the screen first, the full estimate unless
    // the screen rejects the trajectory
    const auto t_risk = Clock::now();
    Assessment a;
    a.lqg = reused && !screen ? reused->lqg
                              : ComputeLqgMp(checker_.robot(), plan.trajectory, noise, s.lqg);
    const std::vector<Eigen::MatrixXd> covariances = a.lqg.PositionCovariances();
    // the start and goal are fixed: their own risk cannot be planned away, so the first and
    // last entries hold it on top of an even share of the rest. (An even share of all of
    // chance would leave the goal's segment violated whatever the plan, and the hit-in
    // distance next to the goal growing until the motion into it takes a detour.)
    auto allocate = [&](double start_risk, double goal_risk) {
      const double endpoints = start_risk + goal_risk;
      double rest = s.chance - endpoints;
      if (endpoints > s.chance) {
        too_risky = fmt::format("the start and goal of the first plan alone have estimated "
                                "risk {:.4f} > chance {}", endpoints, s.chance);
        budget = endpoints + kRestShare * s.chance;
        rest = kRestShare * s.chance;
      }
      bound.assign(n, rest / n);
      bound.front() += start_risk;
      bound.back() += goal_risk;
    };
    screened = false;
    if (screen) {
      if (iteration == 0) {
        const Trajectory& tr = plan.trajectory;
        allocate(WaypointRisk(checker_, tr.q.front(), covariances.front(), s.risk),
                 WaypointRisk(checker_, tr.q.back(), covariances.back(), s.risk));
      }
      TrajectoryRisk quick =
          EstimateTrajectoryRisk(checker_, plan.trajectory, covariances, *screen);
      if (quick.total > s.screen_factor * budget) {
        a.risk = std::move(quick);
        screened = true;
      }
    }
    if (!screened && reused) {
      a.risk = reused->risk;
      reused_seconds = reused->seconds;
    } else if (!screened) {
      a.risk = EstimateTrajectoryRisk(checker_, plan.trajectory, covariances, s.risk);
    }
    if (iteration == 0 && !screen) allocate(a.risk.waypoint.front(), a.risk.waypoint.back());
    const std::vector<double> risks = TestedRisks(a.risk, s);
    result.plan = std::move(plan);
    result.lqg = std::move(a.lqg);
    result.risk = std::move(a.risk);
    result.bound = bound;
    PChekovIteration it;
    it.risk = risks;
    it.bound = bound;
    it.hit_in = hit_in;
    it.penalties = static_cast<int>(penalties.size());
    it.total_risk = result.risk.total;
    it.screened = screened;
    it.planning_seconds = planning_seconds;
    it.risk_seconds = reused && !screen ? reused->iterations[0].risk_seconds
                                        : Since(t_risk) + (reused ? reused_seconds : 0.0);
    result.iterations.push_back(it);
    spdlog::debug("p-chekov iteration {}: total risk {:.4f}{}; risks {}; bounds {}", iteration + 1,
                  result.risk.total, screened ? " (screen)" : "", FormatRisks(risks),
                  FormatRisks(bound));
    if (best.iteration < 0 || result.risk.total < best.risk.total) {
      best = {iteration, result.plan, result.lqg, result.risk, result.bound, screened};
    }

    // risk test
    std::vector<int> violated;
    for (int i = 0; i < n; ++i) {
      if (risks[i] > bound[i]) violated.push_back(i);
    }
    // the chance constraint is on the sum: a total within budget meets it even when single
    // entries exceed their bounds, whose slack then goes evenly to every entry
    if (!violated.empty() && result.risk.total <= budget) {
      for (int i = 0; i < n; ++i) result.bound[i] = risks[i] + (budget - result.risk.total) / n;
      violated.clear();
    }
    if (violated.empty()) {
      return finish(PChekovStatus::kSuccess,
                    fmt::format("estimated {} risk {:.4f} <= {}", ToString(s.risk.mode),
                                result.risk.total, against()));
    }

    // hit-in distances and penalties at the offending interior waypoints; reallocation
    std::vector<bool> offending(T, false);
    for (int i : violated) {
      offending[i] = true;
      if (!Discrete(s)) offending[i + 1] = true;  // a segment's both ends
    }
    for (int w = 1; w + 1 < T; ++w) {
      if (!offending[w]) continue;
      hit_in[w] = std::min(hit_in[w] + s.d_step, max_hit_in);
      penalties.push_back({w, result.plan.trajectory.q[w]});
    }
    bound = ReallocateRisk(bound, risks, budget, s.alpha, s.eta);
  }
  settle();
  return finish(PChekovStatus::kRiskNotMet,
                fmt::format("iteration limit {}; estimated risk {:.4f} > {}",
                            s.max_iterations, result.risk.total, against()));
}

}  // namespace pchekov
