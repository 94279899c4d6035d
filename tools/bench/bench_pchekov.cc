// pchekov bench pchekov: p-Chekov's planning time and loop iterations beside deterministic
// Chekov's, on the same sampled queries in one run, and the risk estimate against its query
// floor: the time inside the collision and distance queries it made (the estimate times them),
// and beside it those queries priced at unit costs measured here on states of the waypoints'
// distributions (node queries along the segments, nearer the obstacles, cost more).
#include <spdlog/fmt/fmt.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cmath>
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
#include "pchekov/quadrature.h"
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
  int threads = 0;  // risk estimation threads (0: all cores)
  bool filter = false;  // skip queries the experiment would filter, sample on until enough pass
  bool json = false;
  CLI::Option* trajectory_samples = nullptr;
};

// the full risk estimate of the plan p-Chekov returned: its time and its queries
struct EstimateCost {
  double seconds = NAN;
  long checks = 0;          // c(q)
  long node_queries = 0;    // Clearance at kNodeQueryDistance
  long center_queries = 0;  // Clearance at up to max_query_distance
  double query_seconds = NAN;  // inside those queries, summed over the estimate's threads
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
  EstimateCost estimate;
};

// the speed issue's goals, on every scene
constexpr double kChekovGoalSeconds = 0.05;       // median deterministic Chekov plan
constexpr double kPChekovGoalSeconds = 0.2;       // median p-Chekov plan
constexpr double kPChekovP90GoalSeconds = 1.0;    // its 90th percentile
constexpr double kFloorGoalRatio = 1.3;           // risk estimate / its query floor

// the paper's p-Chekov planning time (Table I, s), NaN for scenes not in the paper
double PaperSeconds(PaperScenario scenario) {
  if (scenario == PaperScenario::kPole) return 19.34;
  if (scenario == PaperScenario::kContainer) return 31.17;
  return NAN;
}

// states to price queries on: kStatesPerWaypoint draws from each waypoint's N(q_t, Sigma_t) of
// each plan, where the estimate's nodes lie
constexpr int kStatesPerWaypoint = 8;

void AddPricingStates(const PChekovResult& p, unsigned seed, std::vector<Eigen::VectorXd>* out) {
  const std::vector<Eigen::MatrixXd> covariances = p.lqg.PositionCovariances();
  const Trajectory& trajectory = p.plan.trajectory;
  for (size_t t = 0; t < covariances.size(); ++t) {
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(covariances[t]);
    const Eigen::MatrixXd root = eigen.eigenvectors() *
                                 eigen.eigenvalues().cwiseMax(0).cwiseSqrt().asDiagonal();
    const Eigen::MatrixXd y = RandomNormalPoints(static_cast<int>(root.rows()),
                                                 kStatesPerWaypoint, seed + 7919 * t);
    for (int k = 0; k < kStatesPerWaypoint; ++k) out->push_back(trajectory.q[t] + root * y.col(k));
  }
}

// measured cost of one query of each kind (s), on one thread
struct UnitCosts {
  int states = 0;
  double check = NAN, node_query = NAN, center_query = NAN;
};

UnitCosts MeasureUnitCosts(const CollisionChecker& checker,
                           const std::vector<Eigen::VectorXd>& states) {
  UnitCosts u;
  u.states = static_cast<int>(states.size());
  if (states.empty()) return u;
  DataPtr d = checker.robot().MakeData();
  volatile long sink = 0;  // keeps the calls from being optimized away
  auto per_call = [&](auto&& query) {
    const auto t0 = Clock::now();
    for (const Eigen::VectorXd& q : states) query(q);
    return SecondsSince(t0) / states.size();
  };
  u.check = per_call([&](const Eigen::VectorXd& q) { sink += checker.InCollision(d.get(), q); });
  u.node_query = per_call([&](const Eigen::VectorXd& q) {
    sink += checker.Clearance(d.get(), q, kNodeQueryDistance).min_distance > 0;
  });
  const double far = checker.settings().max_query_distance;
  u.center_query = per_call([&](const Eigen::VectorXd& q) {
    sink += checker.Clearance(d.get(), q, far).min_distance > 0;
  });
  return u;
}

// what an estimate's queries cost at the unit costs, spread over the estimate's threads
double FloorSeconds(const EstimateCost& e, const UnitCosts& u, unsigned threads) {
  return (e.checks * u.check + e.node_queries * u.node_query + e.center_queries * u.center_query) /
         threads;
}

std::string Verdict(bool met) { return met ? "met" : "NOT met"; }

int RunBenchPChekov(BenchPChekovOptions o) {
  EstimateTrajectoryRiskWhenAsked(o.pchekov, *o.trajectory_samples);
  const Robot robot = Robot::Load(ResolveScene(o.scene), o.arm);
  const CollisionChecker checker(robot);
  ValidatePChekovSettings(checker, o.pchekov);
  const double paper_seconds = PaperSeconds(PaperScenarioOf(robot));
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
  std::vector<Eigen::VectorXd> pricing_states;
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
        fmt::print(stderr, "sampled query {}: start risk {:.4f}, goal risk {:.4f}: filtered\n", sampled,
                   risk.waypoint.front(), risk.waypoint.back());
        continue;
      }
    }
    ++i;
    t0 = Clock::now();
    const PChekovResult p = pchekov.Plan(q.start, q.goal, nullptr, Context(o.threads));
    r.pchekov_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    r.status = p.status;
    r.iterations = static_cast<int>(p.iterations.size());
    if (!p.iterations.empty()) r.total_risk = p.risk.total;
    for (const auto& it : p.iterations) {
      r.risk_seconds += it.risk_seconds;
      r.screened += it.screened;
    }
    if (!p.iterations.empty()) {
      r.estimate = {p.risk.seconds, p.risk.collision_checks,
                    p.risk.distance_queries - p.risk.center_queries, p.risk.center_queries,
                    p.risk.query_seconds};
      AddPricingStates(p, o.seed + sampled, &pricing_states);
    }
    fmt::print(stderr,
               "query {:>2}/{}: chekov {} {:.3f} s | p-chekov {} after {} iterations ({} screened "
               "out), risk {:.4f}, {:.3f} s (risk estimate {:.3f} s)\n",
               i, o.queries, r.chekov_ok ? "ok  " : "FAIL", r.chekov_seconds, ToString(r.status),
               r.iterations, r.screened, r.total_risk, r.pchekov_seconds, r.risk_seconds);
    rows.push_back(r);
  }

  std::vector<double> chekov_times, pchekov_times, risk_times, iterations;
  std::vector<double> estimate_times, floor_times, ratios, checks, node_queries, center_queries;
  std::vector<double> query_floor_times, query_ratios;
  int met = 0, too_risky = 0, screened = 0, iteration_count = 0;
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  const unsigned threads = o.threads > 0 ? o.threads : cores;
  const UnitCosts unit = MeasureUnitCosts(checker, pricing_states);
  for (const Row& r : rows) {
    screened += r.screened;
    iteration_count += r.iterations;
    chekov_times.push_back(r.chekov_seconds);
    pchekov_times.push_back(r.pchekov_seconds);
    risk_times.push_back(r.risk_seconds);
    iterations.push_back(r.iterations);
    met += r.status == PChekovStatus::kSuccess;
    too_risky += r.status == PChekovStatus::kStartOrGoalTooRisky;
    if (std::isnan(r.estimate.seconds)) continue;
    const double floor = FloorSeconds(r.estimate, unit, threads);
    estimate_times.push_back(r.estimate.seconds);
    floor_times.push_back(floor);
    ratios.push_back(r.estimate.seconds / floor);
    query_floor_times.push_back(r.estimate.query_seconds / threads);
    query_ratios.push_back(r.estimate.seconds / query_floor_times.back());
    checks.push_back(r.estimate.checks);
    node_queries.push_back(r.estimate.node_queries);
    center_queries.push_back(r.estimate.center_queries);
  }
  const double chekov_median = Median(chekov_times);
  const double median = Median(pchekov_times), p90 = P90(pchekov_times);
  const double priced_ratio = Median(ratios), ratio = Median(query_ratios);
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
                      {"total_risk", Number(r.total_risk)},
                      {"estimate_seconds", Number(r.estimate.seconds)},
                      {"estimate_collision_checks", r.estimate.checks},
                      {"estimate_node_queries", r.estimate.node_queries},
                      {"estimate_center_queries", r.estimate.center_queries},
                      {"estimate_query_seconds", Number(r.estimate.query_seconds)}});
    }
    nlohmann::json out = {
        {"scene", robot.scene_path()},
        {"queries", o.queries},
        {"seed", o.seed},
        {"cores", cores},
        {"threads", threads},
        {"chance", o.pchekov.chance},
        {"estimator", ToString(o.pchekov.risk.estimator)},
        {"nodes", o.pchekov.risk.nodes},
        {"samples", o.pchekov.risk.samples},
        {"mode", ToString(o.pchekov.risk.mode)},
        {"screen_samples", o.pchekov.screen_samples},
        {"screen_factor", o.pchekov.screen_factor},
        {"initial_hit_in", o.pchekov.initial_hit_in},
        {"subproblem_solver",
         o.pchekov.chekov.trajopt.ipopt_subproblems ? "ipopt" : "interior-point"},
        {"filter", o.filter},
        {"sampled_queries", sampled},
        {"filtered_queries", filtered},
        {"chekov", {{"median_seconds", chekov_median}, {"p90_seconds", P90(chekov_times)}}},
        {"pchekov",
         {{"median_seconds", median},
          {"p90_seconds", p90},
          {"median_risk_seconds", Median(risk_times)},
          {"median_iterations", Median(iterations)},
          {"screened_iterations", screened},
          {"all_iterations", iteration_count},
          {"chance_met", met},
          {"start_or_goal_too_risky", too_risky}}},
        {"estimate",
         {{"median_seconds", Number(Median(estimate_times))},
          {"median_collision_checks", Number(Median(checks))},
          {"median_node_queries", Number(Median(node_queries))},
          {"median_center_queries", Number(Median(center_queries))},
          {"unit_cost_states", unit.states},
          {"unit_seconds",
           {{"collision_check", Number(unit.check)},
            {"node_query", Number(unit.node_query)},
            {"center_query", Number(unit.center_query)}}},
          {"median_priced_floor_seconds", Number(Median(floor_times))},
          {"median_ratio_to_priced_floor", Number(priced_ratio)},
          {"median_floor_seconds", Number(Median(query_floor_times))},
          {"median_ratio_to_floor", Number(ratio)}}},
        {"goals",
         {{"chekov_median_seconds", kChekovGoalSeconds},
          {"pchekov_median_seconds", kPChekovGoalSeconds},
          {"pchekov_p90_seconds", kPChekovP90GoalSeconds},
          {"estimate_ratio_to_floor", kFloorGoalRatio}}},
        {"paper_seconds", Number(paper_seconds)},
        {"runs", runs}};
    fmt::print("{}\n", out.dump(2));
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
  fmt::print("p-Chekov benchmark: {}, {} queries (seed {}), chance {:.3g}, {} {}, {}, {}, {} mode, "
             "{} subproblems, {} cores\n",
             robot.scene_path(), o.queries, o.seed, o.pchekov.chance,
             ToString(o.pchekov.risk.estimator), budget, screen, first,
             ToString(o.pchekov.risk.mode),
             o.pchekov.chekov.trajopt.ipopt_subproblems ? "Ipopt" : "interior-point", cores);
  if (o.filter) {
    fmt::print("  filtered as the experiment (start or goal risk above {:.3g} on Chekov's plan): "
               "{} of {} sampled queries\n",
               filter_limit, filtered, sampled);
  }
  auto row = [](const std::string& label, double a, double b, int digits) {
    fmt::print("  {:<30} {:>10.{}f} {:>10.{}f}\n", label, a, digits, b, digits);
  };
  fmt::print("  {:<30} {:>10} {:>10}\n", "planning time (s)", "median", "p90");
  row("deterministic Chekov", chekov_median, P90(chekov_times), 3);
  row("p-Chekov", median, p90, 3);
  row("  of which risk estimation", Median(risk_times), P90(risk_times), 3);
  row("p-Chekov iterations", Median(iterations), P90(iterations), 1);
  fmt::print("  iterations the screen rejected without the full estimate: {} of {}\n", screened,
             iteration_count);
  fmt::print("  p-Chekov met the chance constraint (estimate) on {} of {} queries; start or goal "
             "too risky on {}\n",
             met, o.queries, too_risky);
  fmt::print("  p-Chekov / Chekov median time: {:.1f}x\n", median / chekov_median);
  fmt::print("  the returned plan's risk estimate, medians over the queries: {:.4f} s, {:.0f} "
             "collision checks, {:.0f} node and {:.0f} centre distance queries\n",
             Median(estimate_times), Median(checks), Median(node_queries),
             Median(center_queries));
  fmt::print("  unit costs (1 thread, {} states drawn from the plans' waypoint distributions): "
             "c(q) {:.1f} us, node query ({:g} m) {:.1f} us, centre query ({:g} m) {:.1f} us\n",
             unit.states, 1e6 * unit.check, kNodeQueryDistance, 1e6 * unit.node_query,
             checker.settings().max_query_distance, 1e6 * unit.center_query);
  fmt::print(
      "  priced floor (queries x unit costs / {} threads): median {:.4f} s; estimate / "
      "priced floor: median {:.2f}x\n",
      threads, Median(floor_times), priced_ratio);
  fmt::print(
      "  query floor (time inside the estimate's own queries / {} threads): median {:.4f} "
      "s; estimate / floor: median {:.2f}x\n",
      threads, Median(query_floor_times), ratio);
  fmt::print("  goals: Chekov median <= {:g} s: {:.3f} s, {}; p-Chekov median <= {:g} s: {:.3f} "
             "s, {}; p90 <= {:g} s: {:.3f} s, {}; estimate <= {:g}x its floor: {:.2f}x, {}",
             kChekovGoalSeconds, chekov_median, Verdict(chekov_median <= kChekovGoalSeconds),
             kPChekovGoalSeconds, median, Verdict(median <= kPChekovGoalSeconds),
             kPChekovP90GoalSeconds, p90, Verdict(p90 <= kPChekovP90GoalSeconds),
             kFloorGoalRatio, ratio, Verdict(ratio <= kFloorGoalRatio));
  if (!std::isnan(paper_seconds)) fmt::print(" (the paper's p-Chekov: {:.2f} s)", paper_seconds);
  fmt::print("\n");
  return 0;
}

}  // namespace

void AddBenchPChekovCommand(CLI::App& bench, Run& run) {
  auto o = std::make_shared<BenchPChekovOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "pchekov", "p-Chekov against deterministic Chekov on the same sampled queries: planning "
                 "time median/p90, risk estimation time, loop iterations, chance constraints "
                 "met, the risk estimate against its query floor (the time inside its own "
                 "queries, query_seconds; beside it those queries priced at unit costs), the "
                 "speed goals");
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
  AddLoopOptions(*cmd, o->pchekov);
  o->trajectory_samples = AddRiskMeasureOptions(*cmd, o->pchekov);
  AddSubproblemSolverOption(*cmd, o->pchekov.chekov.trajopt);
  AddControlPeriodOption(*cmd, o->pchekov.lqg);
  cmd->add_option("--threads", o->threads,
                  "risk estimation threads (0: all cores); the floor divides by them")
      ->capture_default_str()
      ->check(CLI::Range(0, 1024));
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
