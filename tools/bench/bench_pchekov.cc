// pchekov bench pchekov: p-Chekov's planning time and loop iterations beside deterministic
// Chekov's, on the same sampled queries in one run.
#include <spdlog/fmt/fmt.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "bench_stats.h"
#include "commands.h"
#include "pchekov/collision.h"
#include "pchekov/data.h"
#include "pchekov/error.h"
#include "pchekov/experiment.h"
#include "pchekov/pchekov.h"
#include "pchekov/planner.h"
#include "pchekov/queries.h"
#include "pchekov/roadmap.h"
#include "pchekov/robot.h"

namespace pchekov::cli {
namespace {

using Clock = std::chrono::steady_clock;

struct BenchPChekovOptions {
  std::string scene = "pole";
  std::string arm;  // empty: the scene's planning arm
  int queries = 10;
  unsigned seed = 1;
  std::string cache_dir;  // empty: DefaultCacheDir()
  PChekovSettings pchekov;
  RoadmapSettings roadmap;
  bool filter = false;  // skip queries the experiment would filter, sample on until enough pass
  bool json = false;
};

struct Row {
  double chekov_seconds = 0;
  bool chekov_ok = false;
  double pchekov_seconds = 0;
  PChekovStatus status = PChekovStatus::kPlanningFailure;
  int iterations = 0;
  int screened = 0;  // iterations the screen rejected without the full estimate
  double total_risk = NAN;
  double risk_seconds = 0;  // LQG-MP and risk estimation, summed over the iterations
};

struct SceneGoal {
  double median_seconds = NAN;  // the goal for the median p-Chekov time (s)
  double paper_seconds = NAN;   // the paper's p-Chekov planning time (Table I, s)
};

SceneGoal GoalFor(PaperScenario scenario) {
  if (scenario == PaperScenario::kPole) return {0.5, 19.34};
  if (scenario == PaperScenario::kContainer) return {1.0, 31.17};
  return {};
}

int RunBenchPChekov(BenchPChekovOptions o) {
  const Robot robot = Robot::Load(ResolveScene(o.scene), o.arm);
  const CollisionChecker checker(robot);
  ValidatePChekovSettings(checker, o.pchekov);
  const SceneGoal goal = GoalFor(PaperScenarioOf(robot));
  const Roadmap roadmap = Roadmap::LoadOrBuild(
      checker, o.roadmap, o.cache_dir.empty() ? DefaultCacheDir() : o.cache_dir);
  const Chekov chekov(checker, roadmap, o.pchekov.chekov);
  const PChekov pchekov(checker, roadmap, o.pchekov);
  // --filter: the experiment's rule, on deterministic Chekov's plan (its risk estimate is
  // timed in neither planner); the sampled queries are a prefix of a longer sample
  const double filter_limit = ExperimentSettings().tolerance * o.pchekov.chance;
  constexpr int kMaxSampledPerQuery = 100;
  std::vector<Query> queries = SampleQueries(checker, o.queries, o.seed);
  int sampled = 0, filtered = 0;

  std::vector<Row> rows;
  for (int i = 0; i < o.queries;) {
    if (sampled == static_cast<int>(queries.size())) {
      if (sampled >= kMaxSampledPerQuery * o.queries) {
        throw Error(fmt::format(
            "bench pchekov --filter: only {} of {} sampled queries pass the experiment's filter", i,
            sampled));
      }
      queries = SampleQueries(checker, 2 * sampled, o.seed);
    }
    const Query& q = queries[sampled++];
    Row r;
    auto t0 = Clock::now();
    const PlanResult plan = chekov.Plan(q.start, q.goal);
    r.chekov_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    r.chekov_ok = plan.status == PlanStatus::kSuccess;
    if (o.filter && r.chekov_ok) {
      const PChekovResult assessed = EvaluatePlanRisk(checker, plan, o.pchekov);
      const TrajectoryRisk& risk = assessed.risk;
      if (risk.waypoint.front() > filter_limit || risk.waypoint.back() > filter_limit) {
        ++filtered;
        std::fprintf(stderr, "sampled query %d: start risk %.4f, goal risk %.4f: filtered\n",
                     sampled, risk.waypoint.front(), risk.waypoint.back());
        continue;
      }
    }
    ++i;
    t0 = Clock::now();
    const PChekovResult p = pchekov.Plan(q.start, q.goal);
    r.pchekov_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    r.status = p.status;
    r.iterations = static_cast<int>(p.iterations.size());
    if (!p.iterations.empty()) r.total_risk = p.risk.total;
    for (const auto& it : p.iterations) {
      r.risk_seconds += it.risk_seconds;
      r.screened += it.screened;
    }
    std::fprintf(stderr,
                 "query %2d/%d: chekov %s %.3f s | p-chekov %s after %d iterations (%d screened "
                 "out), risk %.4f, %.3f s (risk estimate %.3f s)\n",
                 i, o.queries, r.chekov_ok ? "ok  " : "FAIL", r.chekov_seconds,
                 ToString(r.status).c_str(), r.iterations, r.screened, r.total_risk,
                 r.pchekov_seconds, r.risk_seconds);
    rows.push_back(r);
  }

  std::vector<double> chekov_times, pchekov_times, risk_times, iterations;
  int met = 0, too_risky = 0, screened = 0, iteration_count = 0;
  for (const Row& r : rows) {
    screened += r.screened;
    iteration_count += r.iterations;
    chekov_times.push_back(r.chekov_seconds);
    pchekov_times.push_back(r.pchekov_seconds);
    risk_times.push_back(r.risk_seconds);
    iterations.push_back(r.iterations);
    met += r.status == PChekovStatus::kSuccess;
    too_risky += r.status == PChekovStatus::kStartOrGoalTooRisky;
  }
  const double median = Median(pchekov_times);
  const unsigned cores = std::thread::hardware_concurrency();
  if (o.json) {
    nlohmann::json runs = nlohmann::json::array();
    for (const Row& r : rows) {
      runs.push_back({{"chekov_success", r.chekov_ok},
                      {"chekov_seconds", r.chekov_seconds},
                      {"pchekov_status", ToString(r.status)},
                      {"pchekov_seconds", r.pchekov_seconds},
                      {"pchekov_risk_seconds", r.risk_seconds},
                      {"iterations", r.iterations},
                      {"screened_iterations", r.screened},
                      {"total_risk", Number(r.total_risk)}});
    }
    nlohmann::json out = {
        {"scene", robot.scene_path()},
        {"queries", o.queries},
        {"seed", o.seed},
        {"cores", cores},
        {"chance", o.pchekov.chance},
        {"estimator", ToString(o.pchekov.risk.estimator)},
        {"nodes", o.pchekov.risk.nodes},
        {"samples", o.pchekov.risk.samples},
        {"mode", ToString(o.pchekov.risk.mode)},
        {"screen_samples", o.pchekov.screen_samples},
        {"screen_factor", o.pchekov.screen_factor},
        {"initial_hit_in", o.pchekov.initial_hit_in},
        {"filter", o.filter},
        {"sampled_queries", sampled},
        {"filtered_queries", filtered},
        {"chekov", {{"median_seconds", Median(chekov_times)}, {"p90_seconds", P90(chekov_times)}}},
        {"pchekov",
         {{"median_seconds", median},
          {"p90_seconds", P90(pchekov_times)},
          {"median_risk_seconds", Median(risk_times)},
          {"median_iterations", Median(iterations)},
          {"screened_iterations", screened},
          {"all_iterations", iteration_count},
          {"chance_met", met},
          {"start_or_goal_too_risky", too_risky}}},
        {"goal_median_seconds", Number(goal.median_seconds)},
        {"paper_seconds", Number(goal.paper_seconds)},
        {"runs", runs}};
    std::printf("%s\n", out.dump(2).c_str());
    return 0;
  }
  // GH: n nodes per dimension; MC/QMC: sample points per waypoint
  const RiskSettings& risk = o.pchekov.risk;
  const std::string budget = risk.estimator == RiskEstimator::kGaussHermite
                                 ? fmt::format("n={}", risk.nodes)
                                 : fmt::format("{} samples", SamplePoints(risk, robot.dof()));
  const std::string screen = ScreenSettings(o.pchekov, robot.dof())
                                 ? fmt::format("screen qmc {} samples above {:.3g}x chance",
                                               o.pchekov.screen_samples, o.pchekov.screen_factor)
                                 : "no screen";
  const std::string first = o.pchekov.initial_hit_in > 0
                                ? fmt::format("initial hit-in {:.3g} m", o.pchekov.initial_hit_in)
                                : "no initial hit-in";
  std::printf(
      "p-Chekov benchmark: %s, %d queries (seed %u), chance %.3g, %s %s, %s, %s, %s mode, "
      "%u cores\n",
      robot.scene_path().c_str(), o.queries, o.seed, o.pchekov.chance,
      ToString(o.pchekov.risk.estimator).c_str(), budget.c_str(), screen.c_str(), first.c_str(),
      ToString(o.pchekov.risk.mode).c_str(), cores);
  if (o.filter) {
    std::printf(
        "  filtered as the experiment (start or goal risk above %.3g on Chekov's plan): "
        "%d of %d sampled queries\n",
        filter_limit, filtered, sampled);
  }
  std::printf("  %-30s %10s %10s\n", "planning time (s)", "median", "p90");
  std::printf("  %-30s %10.3f %10.3f\n", "deterministic Chekov", Median(chekov_times),
              P90(chekov_times));
  std::printf("  %-30s %10.3f %10.3f\n", "p-Chekov", median, P90(pchekov_times));
  std::printf("  %-30s %10.3f %10.3f\n", "  of which risk estimation", Median(risk_times),
              P90(risk_times));
  std::printf("  %-30s %10.1f %10.1f\n", "p-Chekov iterations", Median(iterations), P90(iterations));
  std::printf("  iterations the screen rejected without the full estimate: %d of %d\n", screened,
              iteration_count);
  std::printf("  p-Chekov met the chance constraint (estimate) on %d of %d queries; start or goal "
              "too risky on %d\n", met, o.queries, too_risky);
  std::printf("  p-Chekov / Chekov median time: %.1fx\n", median / Median(chekov_times));
  if (!std::isnan(goal.median_seconds)) {
    std::printf("  goal: median p-Chekov time <= %.1f s: %.3f s, %s (the paper: %.2f s)\n",
                goal.median_seconds, median, median <= goal.median_seconds ? "met" : "NOT met",
                goal.paper_seconds);
  }
  return 0;
}

}  // namespace

void AddBenchPChekovCommand(CLI::App& bench, Run& run) {
  auto o = std::make_shared<BenchPChekovOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "pchekov", "p-Chekov against deterministic Chekov on the same sampled queries: planning "
                 "time median/p90, risk estimation time, loop iterations, chance constraints met");
  AddSceneOption(*cmd, o->scene, o->arm);
  cmd->add_option("--queries", o->queries, "sampled start/goal queries")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--seed", o->seed, "query sampling seed")->capture_default_str();
  cmd->add_option("--chance", o->pchekov.chance, "chance constraint Delta, in (0, 1)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  AddRiskOptions(*cmd, o->pchekov.risk);
  AddScreenOptions(*cmd, o->pchekov);
  AddInitialHitInOption(*cmd, o->pchekov);
  AddSubproblemSolverOption(*cmd, o->pchekov.chekov.trajopt);
  AddControlPeriodOption(*cmd, o->pchekov.lqg);
  cmd->add_option("--cache-dir", o->cache_dir,
                  "roadmap cache folder (default: $PCHEKOV_CACHE_DIR, else "
                  "$XDG_CACHE_HOME/pchekov or ~/.cache/pchekov)");
  cmd->add_flag("--filter", o->filter,
                "skip sampled queries whose start or goal risk on deterministic Chekov's plan "
                "exceeds 150% of --chance, as the experiment does, and sample on until --queries "
                "pass");
  cmd->add_flag("--json", o->json, "print JSON instead of the table");
  cmd->callback([&run, o] { run = [o] { return RunBenchPChekov(*o); }; });
}

}  // namespace pchekov::cli
