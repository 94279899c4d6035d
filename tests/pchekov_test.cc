#include "pchekov/pchekov.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <numeric>

#include "pchekov/error.h"
#include "pchekov/plan_io.h"
#include "pchekov/queries.h"
#include "planning_scene.h"
#include "test_util.h"

namespace pchekov {
namespace {

using test::Scene;

double Sum(const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0); }

TEST(ReallocateRisk, SumsToChanceShrinksInactiveAndFeedsViolatedByExcess) {
  // waypoint 0 inactive, 1 active (within eta), 2 and 3 violated with excess 0.01 and 0.03
  const std::vector<double> bounds = {0.025, 0.025, 0.025, 0.025};
  const std::vector<double> risks = {0.005, 0.0245, 0.035, 0.055};
  const double alpha = 0.6, eta = 1e-3;
  const std::vector<double> out = ReallocateRisk(bounds, risks, 0.1, alpha, eta);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_NEAR(Sum(out), 0.1, 1e-15);
  EXPECT_NEAR(out[0], alpha * 0.025 + (1 - alpha) * 0.005, 1e-15);  // inactive shrinks
  EXPECT_EQ(out[1], 0.025);                                          // active keeps its bound
  const double residual = 0.1 - (out[0] + 0.025 + 0.025 + 0.025);
  EXPECT_NEAR(out[2] - 0.025, residual * 0.01 / 0.04, 1e-15);        // by excess
  EXPECT_NEAR(out[3] - 0.025, residual * 0.03 / 0.04, 1e-15);
  EXPECT_NEAR((out[3] - 0.025) / (out[2] - 0.025), 3.0, 1e-12);
}

TEST(ReallocateRisk, WithoutViolationsOnlyShrinks) {
  const std::vector<double> bounds = {0.05, 0.05};
  const std::vector<double> risks = {0.01, 0.0};
  const std::vector<double> out = ReallocateRisk(bounds, risks, 0.1, 0.5, 1e-3);
  EXPECT_DOUBLE_EQ(out[0], 0.03);
  EXPECT_DOUBLE_EQ(out[1], 0.025);
}

TEST(ReallocateRisk, BadInputNamesTheProblem) {
  auto message = [](const std::vector<double>& b, const std::vector<double>& r, double chance,
                    double alpha) {
    try {
      ReallocateRisk(b, r, chance, alpha, 1e-3);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message({0.1}, {0.1, 0.2}, 0.1, 0.5).find("1 bounds and 2 risks"), std::string::npos);
  EXPECT_NE(message({0.1}, {0.1}, 1.5, 0.5).find("chance must be in (0, 1)"), std::string::npos);
  EXPECT_NE(message({0.1}, {0.1}, 0.1, 2).find("alpha must be in [0, 1]"), std::string::npos);
  EXPECT_NE(message({0.1}, {-0.1}, 0.1, 0.5).find("entry 0"), std::string::npos);
}

TEST(PChekov, RejectsBadSettings) {
  const test::PlanningScene& scene = Scene("scenes/tabletop_pole.xml");
  // the constructor's error for the defaults changed by `change`, or "accepted"
  auto refusal = [&](auto change) {
    PChekovSettings s;
    change(s);
    try {
      PChekov(scene.checker, scene.roadmap, s);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(refusal([](PChekovSettings& s) { s.refinements = -1; }),
            "PChekov: refinements must be >= 0, got -1");
  EXPECT_EQ(refusal([](PChekovSettings& s) { s.patience = -1; }),
            "PChekov: patience must be >= 0, got -1");
  // too few samples for a 95% interval
  const std::string samples = refusal([](PChekovSettings& s) { s.trajectory_risk.samples = 5; });
  EXPECT_NE(samples.find("trajectory_risk: settings.samples = 5"), std::string::npos) << samples;
  EXPECT_EQ(refusal([](PChekovSettings& s) { s.measure = RiskMeasure::kTrajectory; }),
            "PChekov: risk measure 'trajectory' needs trajectory_risk.samples > 0");
  EXPECT_EQ(RiskMeasureFromString(ToString(RiskMeasure::kTrajectory)), RiskMeasure::kTrajectory);
  EXPECT_EQ(RiskMeasureFromString(ToString(RiskMeasure::kUnion)), RiskMeasure::kUnion);
  try {
    RiskMeasureFromString("sum");
    FAIL() << "accepted the risk measure 'sum'";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "RiskMeasureFromString: unknown risk measure 'sum' (union or trajectory)");
  }
  for (double chance : {0.0, 1.0, -0.5, 2.0}) {
    const std::string message = refusal([chance](PChekovSettings& s) { s.chance = chance; });
    EXPECT_NE(message.find("chance must be in (0, 1)"), std::string::npos)
        << chance << ": " << message;
  }
}

// the paper's loop (the first plan is deterministic Chekov's) on a grid that keeps the tests
// quick: 2^7 Gauss-Hermite nodes
PChekovSettings QuickSettings(RiskMode mode) {
  PChekovSettings s;
  s.risk.estimator = RiskEstimator::kGaussHermite;
  s.risk.nodes = 2;
  s.initial_hit_in = 0;
  s.risk.mode = mode;
  // no wall-clock limits: results must not depend on the machine's speed (sanitizer builds)
  s.chekov.trajopt.time_limit = 1e9;  // and Plan()'s default context has no deadline
  return s;
}

class PChekovScenes : public ::testing::TestWithParam<const char*> {};

// On sampled queries, wherever deterministic Chekov's estimated risk exceeds Delta, p-Chekov's
// plan must meet it (or say why not), and its log must be consistent.
TEST_P(PChekovScenes, MeetsTheChanceConstraintWhereDeterministicChekovDoesNot) {
  const test::PlanningScene& scene = Scene(GetParam());
  const CollisionChecker& checker = scene.checker;
  const PChekovSettings settings = QuickSettings(RiskMode::kContinuous);
  const Chekov chekov(checker, scene.roadmap, settings.chekov);
  const PChekov pchekov(checker, scene.roadmap, settings);
  int risky = 0, met = 0, filtered = 0;
  for (const Query& q : SampleQueries(checker, 12, 7)) {
    const PChekovResult det = EvaluatePlanRisk(checker, chekov.Plan(q.start, q.goal), settings);
    if (det.plan.status != PlanStatus::kSuccess || det.risk.total <= settings.chance) continue;
    EXPECT_EQ(det.status, PChekovStatus::kRiskNotMet);
    const PChekovResult r = pchekov.Plan(q.start, q.goal);
    // no trajectory lowers the start's own risk (the goal's barely changes): the loop shares
    // out their risk plus a tenth of chance and returns its lowest-risk plan, reported as such
    const double ends = det.risk.waypoint.front() + det.risk.waypoint.back();
    if (ends > settings.chance) {
      if (r.status == PChekovStatus::kSuccess) {
        EXPECT_LE(r.risk.total, settings.chance);  // a later plan's goal was safer
      } else {
        EXPECT_EQ(r.status, PChekovStatus::kStartOrGoalTooRisky) << ToString(r.status);
      }
      EXPECT_NE(r.message.find("start and goal"), std::string::npos) << r.message;
      EXPECT_LE(r.risk.total, det.risk.total);  // at worst, the deterministic plan
      for (const PChekovIteration& it : r.iterations) {
        EXPECT_NEAR(Sum(it.bound), ends + 0.1 * settings.chance, 1e-12);
      }
      ++filtered;
      continue;
    }
    ++risky;
    ASSERT_FALSE(r.iterations.empty());
    if (risky == 1) {
      // the deterministic assessment given as the first iteration: the same loop, not redone
      const PChekovResult reused = pchekov.Plan(q.start, q.goal, &det);
      EXPECT_EQ(reused.status, r.status);
      ASSERT_EQ(reused.iterations.size(), r.iterations.size());
      EXPECT_EQ(reused.iterations[0].risk_seconds, det.iterations[0].risk_seconds);
      EXPECT_EQ(reused.risk.total, r.risk.total);
      EXPECT_EQ(reused.plan.trajectory.q, r.plan.trajectory.q);
      EXPECT_GE(reused.seconds, det.plan.timings.total + det.seconds);
      // an assessment of another query is refused
      EXPECT_THROW(pchekov.Plan(q.goal, q.start, &det), Error);
    }
    for (const PChekovIteration& it : r.iterations) {
      EXPECT_NEAR(Sum(it.bound), settings.chance, 1e-12);
      EXPECT_EQ(it.risk.size(), static_cast<size_t>(r.plan.trajectory.size() - 1));
    }
    // the first allocation: the start's and goal's risks on the end segments, the rest of
    // chance shared evenly
    const std::vector<double>& first = r.iterations[0].bound;
    const double share = (settings.chance - ends) / first.size();
    EXPECT_NEAR(first.front(), share + det.risk.waypoint.front(), 1e-12);
    EXPECT_NEAR(first.back(), share + det.risk.waypoint.back(), 1e-12);
    for (size_t i = 1; i + 1 < first.size(); ++i) EXPECT_NEAR(first[i], share, 1e-12);
    std::printf("deterministic risk %.4f; p-chekov: %s, risk %.4f after %zu iterations, %.2f s\n",
                det.risk.total, ToString(r.status).c_str(), r.risk.total, r.iterations.size(),
                r.seconds);
    if (r.status == PChekovStatus::kSuccess) {
      ++met;
      EXPECT_LE(r.risk.total, settings.chance);
      for (size_t i = 0; i < r.bound.size(); ++i) EXPECT_LE(r.risk.segment[i], r.bound[i]);
      EXPECT_GT(r.iterations.size(), 1u);  // deterministic Chekov's plan was not enough
    } else {
      // the plan returned is the lowest-risk one the loop found
      double lowest = r.iterations[0].total_risk;
      for (const PChekovIteration& it : r.iterations) lowest = std::min(lowest, it.total_risk);
      EXPECT_EQ(r.risk.total, lowest);
      EXPECT_FALSE(r.message.empty());
    }
    if (risky == 2) break;
  }
  // in the container scene at the default noise, every sampled goal inside the container (2 cm
  // from its walls) is itself too risky: those cases are reported, as the experiment filters them
  if (std::string(GetParam()).find("container") != std::string::npos && risky == 0) {
    EXPECT_GE(filtered, 1);
    return;
  }
  ASSERT_GE(risky, 1) << "no sampled query was risky for deterministic Chekov";
  EXPECT_GE(met, 1);
}

INSTANTIATE_TEST_SUITE_P(BothScenes, PChekovScenes,
                         ::testing::Values("scenes/tabletop_pole.xml",
                                           "scenes/tabletop_container.xml"),
                         [](const auto& info) {
                           return std::string(info.param).find("pole") != std::string::npos
                                      ? "pole" : "container";
                         });

// Hit-in distances stop 1 mm short of what the checker's query range allows, so a step that
// would overshoot it re-plans with the largest distance TrajOpt accepts instead of ending the
// loop with a refused input.
TEST(PChekov, HitInDistancesStopShortOfTheQueryRange) {
  const test::PlanningScene& scene = Scene("scenes/tabletop_pole.xml");
  const CollisionChecker& checker = scene.checker;
  PChekovSettings settings = QuickSettings(RiskMode::kContinuous);
  settings.d_step = 0.5;  // beyond the 0.3 m query range at the first violation
  settings.max_iterations = 2;
  const double cap =
      checker.settings().max_query_distance - settings.chekov.trajopt.safety_distance - 1e-3;
  const Chekov chekov(checker, scene.roadmap, settings.chekov);
  const PChekov pchekov(checker, scene.roadmap, settings);
  for (const Query& q : SampleQueries(checker, 12, 7)) {
    const PChekovResult det = EvaluatePlanRisk(checker, chekov.Plan(q.start, q.goal), settings);
    if (det.plan.status != PlanStatus::kSuccess || det.risk.total <= settings.chance) continue;
    const PChekovResult r = pchekov.Plan(q.start, q.goal, &det);
    // re-planning at that distance may fail (the arm cannot keep 0.3 m from everything), but
    // as an infeasible problem, not as an input TrajOpt refuses
    EXPECT_EQ(r.message.find("rejected its input"), std::string::npos) << r.message;
    if (r.iterations.size() == 2) {
      const std::vector<double>& hit_in = r.iterations[1].hit_in;
      EXPECT_DOUBLE_EQ(*std::max_element(hit_in.begin(), hit_in.end()), cap);
    } else {
      EXPECT_NE(r.message.find("re-planning with larger hit-in distances failed at iteration 2"),
                std::string::npos) << r.message;
    }
    return;
  }
  FAIL() << "no sampled query was risky for deterministic Chekov";
}

// The screen only rejects: a trajectory leaves the loop with the full estimate of its risk,
// whether it meets the chance constraint or not, and the allocation starts from the full
// estimate of the start's and goal's risks.
TEST(PChekov, TheScreenRejectsClearlyRiskyPlansAndNeverDecidesTheResult) {
  const test::PlanningScene& scene = Scene("scenes/tabletop_pole.xml");
  const CollisionChecker& checker = scene.checker;
  PChekovSettings settings = QuickSettings(RiskMode::kContinuous);  // 128-node full estimate
  settings.screen_samples = 32;
  RiskSettings screen = settings.risk;
  screen.estimator = RiskEstimator::kQuasiMonteCarlo;
  screen.samples = 32;
  const Chekov chekov(checker, scene.roadmap, settings.chekov);
  for (const Query& q : SampleQueries(checker, 12, 7)) {
    const PChekovResult det = EvaluatePlanRisk(checker, chekov.Plan(q.start, q.goal), settings);
    if (det.plan.status != PlanStatus::kSuccess) continue;
    const double ends = det.risk.waypoint.front() + det.risk.waypoint.back();
    const TrajectoryRisk quick =
        EstimateTrajectoryRisk(checker, det.plan.trajectory, det.lqg.PositionCovariances(), screen);
    if (ends > settings.chance || !(quick.total > settings.screen_factor * settings.chance)) {
      continue;
    }
    // one iteration: the screen rejects Chekov's plan, and the plan returned carries its full
    // estimate, not the screen's
    settings.max_iterations = 1;
    const PChekovResult one = PChekov(checker, scene.roadmap, settings).Plan(q.start, q.goal, &det);
    EXPECT_EQ(one.status, PChekovStatus::kRiskNotMet);
    ASSERT_EQ(one.iterations.size(), 1u);
    EXPECT_TRUE(one.iterations[0].screened);
    EXPECT_EQ(one.iterations[0].risk, quick.segment);
    EXPECT_EQ(one.iterations[0].total_risk, quick.total);
    EXPECT_EQ(one.risk.total, det.risk.total);
    EXPECT_EQ(one.risk.segment, det.risk.segment);
    char total[32];
    std::snprintf(total, sizeof total, "estimated risk %.4f", det.risk.total);
    EXPECT_NE(one.message.find(total), std::string::npos) << one.message;
    // the first allocation holds the full estimates of the start's and goal's risks
    const std::vector<double>& bound = one.iterations[0].bound;
    const double share = (settings.chance - ends) / bound.size();
    EXPECT_NEAR(bound.front(), share + det.risk.waypoint.front(), 1e-12);
    EXPECT_NEAR(bound.back(), share + det.risk.waypoint.back(), 1e-12);

    // the whole loop: screened iterations are those far above chance, and the result's risk is
    // the full estimate of the trajectory returned
    settings.max_iterations = 10;
    const PChekovResult r = PChekov(checker, scene.roadmap, settings).Plan(q.start, q.goal);
    ASSERT_GE(r.iterations.size(), 2u);
    for (const PChekovIteration& it : r.iterations) {
      if (it.screened) {
        EXPECT_GT(it.total_risk, settings.screen_factor * settings.chance);
      }
    }
    const TrajectoryRisk full = EstimateTrajectoryRisk(checker, r.plan.trajectory,
                                                       r.lqg.PositionCovariances(), settings.risk);
    EXPECT_EQ(r.risk.total, full.total);
    if (r.status == PChekovStatus::kSuccess) {
      EXPECT_FALSE(r.iterations.back().screened);
      EXPECT_LE(r.risk.total, settings.chance);
    }
    return;
  }
  FAIL() << "no sampled query had a plan the screen rejects";
}

TEST(ScreenSettings, QmcWithTheScreenBudgetOnlyWhereItIsCheaper) {
  PChekovSettings s;
  s.risk.estimator = RiskEstimator::kGaussHermite;  // n = 3: 2187 points
  s.screen_samples = 128;
  s.risk.seed = 9;
  const std::optional<RiskSettings> screen = ScreenSettings(s, 7);
  ASSERT_TRUE(screen.has_value());
  EXPECT_EQ(screen->estimator, RiskEstimator::kQuasiMonteCarlo);
  EXPECT_EQ(screen->samples, 128);
  EXPECT_EQ(screen->seed, 9u);
  EXPECT_EQ(screen->mode, s.risk.mode);
  s.risk.nodes = 2;  // 128 points: the screen would cost as much
  EXPECT_FALSE(ScreenSettings(s, 7).has_value());
  s.risk.estimator = RiskEstimator::kQuasiMonteCarlo;
  s.risk.samples = 512;
  EXPECT_TRUE(ScreenSettings(s, 7).has_value());
  s.screen_samples = 0;
  EXPECT_FALSE(ScreenSettings(s, 7).has_value());
}

// the message of the error constructing a planner with these settings, or "" when none
std::string ConstructionError(const test::PlanningScene& scene, const PChekovSettings& s) {
  try {
    PChekov(scene.checker, scene.roadmap, s);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(PChekov, RejectsBadScreenSettings) {
  const test::PlanningScene& scene = Scene("scenes/tabletop_pole.xml");
  auto message = [&](int samples, double factor) {
    PChekovSettings s;
    s.screen_samples = samples;
    s.screen_factor = factor;
    return ConstructionError(scene, s);
  };
  EXPECT_NE(message(-1, 2).find("screen_samples must be >= 0"), std::string::npos);
  EXPECT_NE(message(128, 0.5).find("screen_factor must be finite and >= 1"), std::string::npos);
  EXPECT_NE(message(128, NAN).find("screen_factor"), std::string::npos);
  EXPECT_EQ(message(0, 1), "");
}

TEST(PChekov, RejectsBadInitialHitIn) {
  const test::PlanningScene& scene = Scene("scenes/tabletop_pole.xml");
  auto message = [&](double h) {
    PChekovSettings s;
    s.initial_hit_in = h;
    return ConstructionError(scene, s);
  };
  EXPECT_NE(message(-0.01).find("initial_hit_in must be finite and >= 0"), std::string::npos);
  EXPECT_NE(message(NAN).find("initial_hit_in must be finite"), std::string::npos);
  // 0.3 m query range, 0.02 m safety distance, 1 mm short: at most 0.279 m
  EXPECT_NE(message(0.2795).find("beyond the largest hit-in distance the collision checker's "
                                 "max_query_distance allows (0.279 m)"),
            std::string::npos)
      << message(0.2795);
  EXPECT_EQ(message(0.279), "");
  PChekovSettings beyond;
  beyond.initial_hit_in = 0.2795;
  EXPECT_THROW(ValidatePChekovSettings(scene.checker, beyond), Error);
  // deterministic Chekov's plan cannot stand for a first plan with a hit-in distance
  PChekovSettings s = QuickSettings(RiskMode::kContinuous);
  const Query q = SampleQueries(scene.checker, 1, 7).front();
  const PChekovResult det = EvaluatePlanRisk(
      scene.checker, Chekov(scene.checker, scene.roadmap, s.chekov).Plan(q.start, q.goal), s);
  s.initial_hit_in = 0.04;
  try {
    PChekov(scene.checker, scene.roadmap, s).Plan(q.start, q.goal, &det);
    FAIL() << "accepted `first` with an initial hit-in distance";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("initial_hit_in > 0"), std::string::npos) << e.what();
  }
}

// The first plan is Chekov's with the initial hit-in distance at every waypoint, or Chekov's
// own where that finds none.
TEST(PChekov, TheFirstPlanKeepsTheInitialHitInDistance) {
  const test::PlanningScene& scene = Scene("scenes/tabletop_pole.xml");
  const CollisionChecker& checker = scene.checker;
  PChekovSettings settings = QuickSettings(RiskMode::kContinuous);
  settings.max_iterations = 1;
  settings.chekov.roadmap_paths = 1;  // one seed: a failure at 0.278 m comes quickly
  settings.chekov.straight_line_seed = false;
  const int T = settings.chekov.trajopt.waypoints;
  const Chekov chekov(checker, scene.roadmap, settings.chekov);
  bool kept = false, fell_back = false;
  for (const Query& q : SampleQueries(checker, 12, 7)) {
    for (double h : {0.04, 0.278}) {
      settings.initial_hit_in = h;
      const PChekovResult r = PChekov(checker, scene.roadmap, settings).Plan(q.start, q.goal);
      const PlanResult with = chekov.Plan(q.start, q.goal, std::vector<double>(T, h), {});
      const PlanResult without = chekov.Plan(q.start, q.goal);
      if (with.status == PlanStatus::kSuccess) {
        ASSERT_EQ(r.iterations.size(), 1u);
        EXPECT_EQ(r.iterations[0].hit_in, std::vector<double>(T, h));
        EXPECT_EQ(r.plan.trajectory.q, with.trajectory.q);
        // every interior waypoint keeps the larger distance, less TrajOpt's ramp from the
        // clearance of the fixed start and goal (5 mm below it, 5 mm more per waypoint)
        const std::vector<double>& c = r.plan.clearance;
        for (int t = 1; t + 1 < T; ++t) {
          const double bound = std::min({settings.chekov.trajopt.safety_distance + h,
                                         std::max(0.0, c.front() - 5e-3 + 5e-3 * t),
                                         std::max(0.0, c.back() - 5e-3 + 5e-3 * (T - 1 - t))});
          EXPECT_GE(c[t], bound - 1e-4) << t;
        }
        kept = true;
      } else if (without.status == PlanStatus::kSuccess) {
        ASSERT_EQ(r.iterations.size(), 1u);
        EXPECT_EQ(r.iterations[0].hit_in, std::vector<double>(T, 0.0));
        EXPECT_EQ(r.plan.trajectory.q, without.trajectory.q);
        fell_back = true;
      }
      if (kept && fell_back) return;
    }
  }
  FAIL() << "the sampled queries did not cover both cases: kept " << kept << ", fell back "
         << fell_back;
}

// The defaults (QMC 512, an initial hit-in distance of 0.04 m, no screen) where deterministic
// Chekov's plan misses Delta: p-Chekov's plan meets it, and the risk it reports is the estimate
// of its own trajectory under its own LQG-MP covariances.
TEST(PChekov, DefaultSettingsMeetTheChanceConstraintWhereDeterministicChekovDoesNot) {
  const test::PlanningScene& scene = Scene("scenes/tabletop_pole.xml");
  const CollisionChecker& checker = scene.checker;
  PChekovSettings settings;
  settings.chekov.trajopt.time_limit = 1e9;
  EXPECT_EQ(settings.trajectory_risk.samples, 0);  // off unless asked for
  settings.trajectory_risk.samples = 1024;
  const int T = settings.chekov.trajopt.waypoints;
  const Chekov chekov(checker, scene.roadmap, settings.chekov);
  const PChekov pchekov(checker, scene.roadmap, settings);
  int met = 0;
  for (const Query& q : SampleQueries(checker, 12, 7)) {
    const PChekovResult det = EvaluatePlanRisk(checker, chekov.Plan(q.start, q.goal), settings);
    if (det.plan.status != PlanStatus::kSuccess || det.risk.total <= settings.chance) continue;
    if (det.risk.waypoint.front() + det.risk.waypoint.back() > settings.chance) continue;
    const PChekovResult r = pchekov.Plan(q.start, q.goal);
    ASSERT_EQ(r.status, PChekovStatus::kSuccess) << r.message;
    EXPECT_LE(r.risk.total, settings.chance);
    ASSERT_FALSE(r.iterations.empty());
    const std::vector<double>& h = r.iterations[0].hit_in;
    EXPECT_TRUE(h == std::vector<double>(T, 0.04) || h == std::vector<double>(T, 0.0));
    const TrajectoryRisk again = EstimateTrajectoryRisk(checker, r.plan.trajectory,
                                                        r.lqg.PositionCovariances(), settings.risk);
    EXPECT_EQ(again.segment, r.risk.segment);
    EXPECT_EQ(again.total, r.risk.total);
    // the whole motion's risk of the plan returned, beside the segments' union bound
    EXPECT_EQ(r.trajectory_risk.samples, 1024);
    EXPECT_LE(r.trajectory_risk.lower, r.trajectory_risk.estimate);
    EXPECT_LE(r.trajectory_risk.estimate, r.trajectory_risk.upper);
    std::printf("p-chekov whole-motion risk %.4f [%.4f, %.4f]\n", r.trajectory_risk.estimate,
                r.trajectory_risk.lower, r.trajectory_risk.upper);
    std::printf("deterministic risk %.4f; p-chekov risk %.4f after %zu iterations, %.2f s\n",
                det.risk.total, r.risk.total, r.iterations.size(), r.seconds);
    if (++met == 2) return;
  }
  FAIL() << "fewer than two sampled queries were risky for deterministic Chekov: " << met;
}

// Refinements: after the first plan that meets chance, each plan's interior hit-in distances
// are halfway between those of the last plan that met it and the last that did not (0 before
// any failed); the plan returned is the last that met it; the loop up to the first that met is
// the loop without refinements.
TEST(PChekov, RefinementsHalveTheHitInTowardTheLastFailureAndKeepTheLastPlanThatMeets) {
  const test::PlanningScene& scene = Scene("scenes/tabletop_pole.xml");
  const CollisionChecker& checker = scene.checker;
  PChekovSettings plain = QuickSettings(RiskMode::kContinuous);
  plain.initial_hit_in = 0.04;
  plain.risk.estimator = RiskEstimator::kQuasiMonteCarlo;  // GH n = 2 sees no risk here
  plain.risk.samples = 256;
  PChekovSettings refined = plain;
  refined.refinements = 4;
  const int T = plain.chekov.trajopt.waypoints;
  const PChekov without(checker, scene.roadmap, plain), with(checker, scene.roadmap, refined);
  int checked = 0, failed_refinements = 0;
  for (const Query& q : SampleQueries(checker, 12, 3)) {
    const PChekovResult r = with.Plan(q.start, q.goal);
    const std::vector<PChekovIteration>& its = r.iterations;
    // a start and goal too risky raise the budget above chance: not this test's case
    if (r.status != PChekovStatus::kSuccess ||
        std::accumulate(its[0].bound.begin(), its[0].bound.end(), 0.0) > plain.chance + 1e-12) {
      continue;
    }
    std::vector<double> failed(T, 0.0), kept;
    int first_met = -1, last_met = -1;
    for (size_t k = 0; k < its.size(); ++k) {
      if (first_met >= 0) {
        for (int w = 1; w + 1 < T; ++w) {
          ASSERT_DOUBLE_EQ(its[k].hit_in[w], 0.5 * (kept[w] + failed[w])) << k << ", " << w;
        }
      }
      const bool met = its[k].total_risk <= plain.chance;
      if (met) {
        if (first_met < 0) first_met = static_cast<int>(k);
        last_met = static_cast<int>(k);
        kept = its[k].hit_in;
      } else {
        failed = its[k].hit_in;
        failed_refinements += first_met >= 0;
      }
    }
    ASSERT_GE(first_met, 0) << r.message;
    EXPECT_EQ(static_cast<int>(its.size()) - 1 - first_met,
              std::min(refined.refinements, refined.max_iterations - 1 - first_met));
    EXPECT_EQ(r.risk.total, its[last_met].total_risk);
    const PChekovResult p = without.Plan(q.start, q.goal);
    ASSERT_EQ(p.iterations.size(), static_cast<size_t>(first_met + 1)) << p.message;
    EXPECT_EQ(p.risk.total, its[first_met].total_risk);
    ++checked;
  }
  EXPECT_GE(checked, 3);
  EXPECT_GT(failed_refinements, 0) << "every refinement met chance: the failed branch is untested";
}

// Patience K: the loop is the loop without it, cut after the first iteration before the last
// that ends K in a row without a lower risk than the lowest before them; the plan returned is
// the lowest-risk one. The rule is replayed here on the loop without patience.
TEST(PChekov, PatienceEndsTheLoopAfterThatManyIterationsWithoutALowerRisk) {
  const test::PlanningScene& scene = Scene("scenes/tabletop_container.xml");
  PChekovSettings endless = QuickSettings(RiskMode::kContinuous);
  endless.risk.estimator = RiskEstimator::kQuasiMonteCarlo;  // GH n = 2 sees little risk
  endless.risk.samples = 128;
  endless.chance = 0.02;  // often out of reach: long loops
  endless.max_iterations = 6;
  endless.patience = 0;
  PChekovSettings patient = endless;
  patient.patience = 2;
  const PChekov without(scene.checker, scene.roadmap, endless);
  const PChekov with(scene.checker, scene.roadmap, patient);
  int stopped = 0, ran_on = 0;
  for (const Query& q : SampleQueries(scene.checker, 10, 5)) {
    const PChekovResult full = without.Plan(q.start, q.goal);
    const std::vector<PChekovIteration>& its = full.iterations;
    size_t best = 0, stop = its.size();
    for (size_t k = 0; k + 1 < its.size(); ++k) {  // the last one ended the loop anyway
      if (its[k].total_risk < its[best].total_risk) best = k;
      if (k - best >= 2) {
        stop = k + 1;
        break;
      }
    }
    const PChekovResult r = with.Plan(q.start, q.goal);
    ASSERT_EQ(r.iterations.size(), stop) << full.message;
    for (size_t k = 0; k < stop; ++k) {
      EXPECT_EQ(r.iterations[k].total_risk, its[k].total_risk) << k;
    }
    if (stop == its.size()) {
      EXPECT_EQ(r.risk.total, full.risk.total);
      EXPECT_EQ(r.status, full.status);
      ran_on += stop > 2;
      continue;
    }
    ++stopped;
    EXPECT_NE(r.status, PChekovStatus::kSuccess);
    EXPECT_EQ(r.risk.total, its[best].total_risk);
    EXPECT_NE(r.message.find(
                  fmt::format("no lower risk in the 2 iterations after iteration {}", best + 1)),
              std::string::npos)
        << r.message;
  }
  EXPECT_GT(stopped, 0) << "no loop stalled: the rule is untested";
  std::printf("patience 2 stopped %d loops; %d of more than 2 iterations ran on\n", stopped,
              ran_on);
}

// The trajectory measure accepts a plan exactly when the upper end of its whole-motion interval
// is within chance, and that interval is EstimateMotionRisk's on the plan and its LQG-MP; the
// union measure of the same settings keeps its own test.
TEST(PChekov, TrajectoryMeasureAcceptsOnTheWholeMotionInterval) {
  const test::PlanningScene& scene = Scene("scenes/tabletop_pole.xml");
  const CollisionChecker& checker = scene.checker;
  PChekovSettings settings = QuickSettings(RiskMode::kContinuous);
  settings.trajectory_risk.samples = 256;
  settings.measure = RiskMeasure::kTrajectory;
  const Chekov chekov(checker, scene.roadmap, settings.chekov);
  const PChekov pchekov(checker, scene.roadmap, settings);
  int accepted = 0, rejected = 0;
  for (const Query& q : SampleQueries(checker, 6, 11)) {
    const PChekovResult det = EvaluatePlanRisk(checker, chekov.Plan(q.start, q.goal), settings);
    if (det.plan.status != PlanStatus::kSuccess) continue;
    const MotionRisk again =
        EstimateMotionRisk(checker, det.plan.trajectory, det.lqg, settings.trajectory_risk);
    EXPECT_EQ(det.trajectory_risk.upper, again.upper);
    EXPECT_EQ(det.trajectory_risk.estimate, again.estimate);
    const bool within = again.upper <= settings.chance;
    EXPECT_EQ(det.status == PChekovStatus::kSuccess, within) << det.message;
    (within ? accepted : rejected) += 1;
    EXPECT_NE(det.message.find("whole-motion risk"), std::string::npos) << det.message;

    const PChekovResult r = pchekov.Plan(q.start, q.goal);
    if (r.status != PChekovStatus::kSuccess) continue;
    EXPECT_LE(r.trajectory_risk.upper, settings.chance) << r.message;
    const MotionRisk mine =
        EstimateMotionRisk(checker, r.plan.trajectory, r.lqg, settings.trajectory_risk);
    EXPECT_EQ(r.trajectory_risk.upper, mine.upper);
    EXPECT_NE(r.message.find("whole-motion risk"), std::string::npos) << r.message;
  }
  EXPECT_GT(accepted + rejected, 2);
  EXPECT_GT(rejected, 0) << "no deterministic plan was too risky: the test shows nothing";
}

TEST(PlanIo, UncertaintyFieldsRoundTrip) {
  const test::PlanningScene& scene = Scene("scenes/tabletop_pole.xml");
  const CollisionChecker& checker = scene.checker;
  PChekovSettings settings = QuickSettings(RiskMode::kContinuous);
  settings.trajectory_risk.samples = 256;
  const Chekov chekov(checker, scene.roadmap, settings.chekov);
  const Query q = SampleQueries(checker, 1, 5)[0];
  const PChekovResult r = EvaluatePlanRisk(checker, chekov.Plan(q.start, q.goal), settings);
  ASSERT_EQ(r.plan.status, PlanStatus::kSuccess) << r.plan.message;
  const PlanFile plan = MakePlanFile(scene.robot, r, settings, "chekov");
  const PlanFile back = PlanFromJson(PlanToJson(plan), "plan.json");
  const int T = plan.trajectory.size();
  ASSERT_EQ(back.covariance.size(), static_cast<size_t>(T));
  ASSERT_EQ(back.lqr_gains.size(), static_cast<size_t>(T - 1));
  ASSERT_EQ(back.kalman_gains.size(), static_cast<size_t>(T));
  for (int t = 0; t < T; ++t) {
    EXPECT_EQ(back.covariance[t], r.lqg.PositionCovariance(t));
    EXPECT_EQ(back.kalman_gains[t], r.lqg.K[t]);
    EXPECT_EQ(back.risk[t], r.risk.waypoint[t]);
  }
  EXPECT_EQ(back.lqr_gains[3], r.lqg.L[3]);
  EXPECT_EQ(back.segment_risk, r.risk.segment);
  EXPECT_EQ(back.segment_bound, r.bound);
  EXPECT_TRUE(back.bound.empty());
  EXPECT_EQ(back.noise.acceleration_psd, r.noise.acceleration_psd);
  EXPECT_EQ(back.chance, settings.chance);
  EXPECT_EQ(back.total_risk, r.risk.total);
  EXPECT_EQ(back.risk_settings.mode, RiskMode::kContinuous);
  EXPECT_EQ(back.risk_settings.nodes, 2);
  ASSERT_EQ(back.iterations.size(), 1u);
  EXPECT_EQ(back.iterations[0].risk, r.risk.segment);
  EXPECT_FALSE(back.iterations[0].screened);
  PlanFile screened = plan;
  screened.iterations[0].screened = true;
  EXPECT_TRUE(PlanFromJson(PlanToJson(screened), "plan.json").iterations[0].screened);
  // a plan written before the screen existed: every iteration had the full estimate
  std::string old = PlanToJson(screened);
  const size_t key = old.find("\"screened\": true,");
  ASSERT_NE(key, std::string::npos);
  old.erase(key, std::string("\"screened\": true,").size());
  EXPECT_FALSE(PlanFromJson(old, "plan.json").iterations[0].screened);

  // the whole motion's risk: estimated with the settings' samples, within its interval, saved
  const MotionRisk& m = r.trajectory_risk;
  ASSERT_EQ(m.samples, settings.trajectory_risk.samples);
  EXPECT_LE(m.lower, m.estimate);
  EXPECT_LE(m.estimate, m.upper);
  EXPECT_EQ(m.confidence, 0.95);
  EXPECT_EQ(back.trajectory_risk.estimate, m.estimate);
  EXPECT_EQ(back.trajectory_risk.lower, m.lower);
  EXPECT_EQ(back.trajectory_risk.upper, m.upper);
  EXPECT_EQ(back.trajectory_risk.confidence, m.confidence);
  EXPECT_EQ(back.trajectory_risk.samples, m.samples);
  // not estimated: not written, and a plan without it reads as not estimated
  PlanFile none = plan;
  none.trajectory_risk = {};
  const std::string none_text = PlanToJson(none);
  EXPECT_EQ(none_text.find("trajectory_risk"), std::string::npos);
  EXPECT_EQ(PlanFromJson(none_text, "plan.json").trajectory_risk.samples, 0);
  // an estimate outside its interval names the field
  PlanFile outside = plan;
  outside.trajectory_risk.lower = 0.5;
  outside.trajectory_risk.estimate = 0.4;
  outside.trajectory_risk.upper = 0.6;
  try {
    PlanFromJson(PlanToJson(outside), "plan.json");
    FAIL() << "accepted an estimate below its interval";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'trajectory_risk'"), std::string::npos) << e.what();
  }

  // a covariance of the wrong shape names its field
  const std::string text =
      test::ReplaceFirst(PlanToJson(plan), "\"covariance\"", "\"covariance\": [[1]], \"x\"");
  try {
    PlanFromJson(text, "plan.json");
    FAIL() << "accepted a 1 x 1 covariance";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("waypoints[0].covariance"), std::string::npos)
        << e.what();
  }
}

// A plan whose controller acts at control steps between waypoints keeps its control period and
// one gain per control step; without the key a plan has one control step per interval.
TEST(PlanIo, ControlPeriodAndItsGainsRoundTrip) {
  const test::PlanningScene& scene = Scene("scenes/tabletop_pole.xml");
  const CollisionChecker& checker = scene.checker;
  PChekovSettings settings = QuickSettings(RiskMode::kContinuous);
  const Chekov chekov(checker, scene.roadmap, settings.chekov);
  const Query q = SampleQueries(checker, 1, 5)[0];
  const PlanResult det = chekov.Plan(q.start, q.goal);
  ASSERT_EQ(det.status, PlanStatus::kSuccess) << det.message;
  settings.lqg.control_period = det.trajectory.dt / 2.5;  // 3 steps per interval
  const PChekovResult r = EvaluatePlanRisk(checker, det, settings);
  ASSERT_EQ(r.lqg.substeps, 3);
  const int T = det.trajectory.size(), J = 3 * (T - 1) + 1;
  const std::string text = PlanToJson(MakePlanFile(scene.robot, r, settings, "chekov"));
  EXPECT_NE(text.find("\"control_period\""), std::string::npos);
  const PlanFile back = PlanFromJson(text, "plan.json");
  EXPECT_EQ(back.lqg.control_period, settings.lqg.control_period);
  ASSERT_EQ(back.lqr_gains.size(), static_cast<size_t>(J - 1));
  ASSERT_EQ(back.kalman_gains.size(), static_cast<size_t>(J));
  EXPECT_EQ(back.kalman_gains[J - 1], r.lqg.K[J - 1]);
  EXPECT_EQ(back.lqr_gains[4], r.lqg.L[4]);
  ASSERT_EQ(back.covariance.size(), static_cast<size_t>(T));
  EXPECT_EQ(back.covariance[T - 1], r.lqg.PositionCovariance(T - 1));

  auto expect_refused = [](const std::string& text, const std::string& from, const std::string& to,
                           const std::string& needle) {
    const std::string json = test::ReplaceFirst(text, from, to);
    try {
      PlanFromJson(json, "plan.json");
      ADD_FAILURE() << "accepted " << to;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  // the gains of 3 steps per interval without the period that made them
  expect_refused(text, "\"control_period\"", "\"other_key\"", "lqr_gains");
  expect_refused(text, "\"control_period\": ", "\"control_period\": -", "lqg.control_period");
  // the default writes no key (plans written before the option read the same)
  PChekovSettings plain = QuickSettings(RiskMode::kContinuous);
  const PChekovResult r1 = EvaluatePlanRisk(checker, det, plain);
  EXPECT_EQ(PlanToJson(MakePlanFile(scene.robot, r1, plain, "chekov")).find("control_period"),
            std::string::npos);
}

}  // namespace
}  // namespace pchekov
