// pchekov bench risk: accuracy and speed of the collision risk estimators on waypoints near
// obstacles, against a 10^5-sample Monte Carlo reference.
#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "bench_stats.h"
#include "commands.h"
#include "pchekov/collision.h"
#include "pchekov/error.h"
#include "pchekov/lqg.h"
#include "pchekov/path.h"
#include "pchekov/quadrature.h"
#include "pchekov/queries.h"
#include "pchekov/risk.h"
#include "pchekov/robot.h"

namespace pchekov::cli {
namespace {

using Clock = std::chrono::steady_clock;

struct BenchRiskOptions {
  std::string scene = "pole";
  std::string arm;  // empty: the scene's planning arm
  int waypoints = 10;            // test waypoints (each with its own reference)
  int threads = std::max(1u, std::thread::hardware_concurrency());
  unsigned seed = 1;             // query sampling and covariance scaling
  int reference_samples = 100000;
  bool json = false;
};


double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? NAN : s / v.size();
}

// one estimator configuration of the table
struct Row {
  std::string name;
  RiskSettings settings;
  std::vector<double> error, signed_error, seconds;
  long checks = 0, skipped = 0;
};

// a test waypoint: a configuration near an obstacle, its covariance and reference risk
struct TestWaypoint {
  Eigen::VectorXd q, approach;  // the waypoint and a configuration 0.08 m of sweep before it
  Eigen::MatrixXd covariance, approach_covariance;
  double clearance = 0, scale = 1, reference = 0, reference_stderr = 0;
};

TrajectoryRisk Estimate1(const CollisionChecker& checker, const Eigen::VectorXd& q,
                         const Eigen::MatrixXd& covariance, const RiskSettings& settings,
                         const Context& context) {
  Trajectory one;
  one.q = {q};
  RiskSettings s = settings;
  s.mode = RiskMode::kDiscrete;
  return EstimateTrajectoryRisk(checker, one, {covariance}, s, context);
}

int RunBenchRisk(const BenchRiskOptions& o) {
  const auto bench_start = Clock::now();
  const Robot robot = Robot::Load(ResolveScene(o.scene), o.arm);
  const CollisionChecker checker(robot);
  const int dof = robot.dof();
  const Eigen::VectorXd& radii = checker.sweep_radii();
  const NoiseModel noise = robot.noise();
  std::mt19937 rng(o.seed);
  const Context context{o.threads};

  // test waypoints: along the straight joint-space line from a sampled start towards its goal
  // (on the pole scene, on either side of the pole), the first state within a random clearance in
  // [1, 4] cm of an obstacle; its covariance is LQG-MP's at that point of the line, scaled so
  // that the risk comes near a random target in [1, 25]%
  std::vector<TestWaypoint> tests;
  const std::vector<Query> queries = SampleQueries(checker, 3 * o.waypoints, o.seed);
  RiskSettings scaling;
  scaling.estimator = RiskEstimator::kQuasiMonteCarlo;
  scaling.samples = 4096;
  for (const Query& query : queries) {
    if (static_cast<int>(tests.size()) == o.waypoints) break;
    const double target_clearance = std::uniform_real_distribution<double>(0.01, 0.04)(rng);
    const double target_risk = std::exp(
        std::uniform_real_distribution<double>(std::log(0.01), std::log(0.25))(rng));
    const Eigen::VectorXd dq = query.goal - query.start;
    const int steps = std::max(2, static_cast<int>(std::ceil(radii.dot(dq.cwiseAbs()) / 0.002)));
    int hit = -1;
    double clearance = 0;
    for (int k = 0; k <= steps; ++k) {
      clearance = checker.MinDistance(query.start + dq * (static_cast<double>(k) / steps), 0.1);
      if (clearance < target_clearance) {
        hit = k;
        break;
      }
    }
    if (hit <= 0 || clearance <= 0.002) continue;
    TestWaypoint w;
    const double s = static_cast<double>(hit) / steps;
    w.q = query.start + s * dq;
    w.clearance = clearance;
    const double back = std::max(0.0, s - 0.08 / radii.dot(dq.cwiseAbs()));
    w.approach = query.start + back * dq;
    // lqg-mp along the line, 20 waypoints at 0.6 rad/s peak joint speed
    const Path line = Resample({query.start, query.goal}, 20);
    const double dt = std::max(0.05, dq.cwiseAbs().maxCoeff() / 19 / 0.6);
    const LqgResult lqg = ComputeLqgMp(robot, TimeParameterize(line, dt), noise);
    const Eigen::MatrixXd base = lqg.PositionCovariance(std::clamp(
        static_cast<int>(std::lround(s * 19)), 1, 19));
    const Eigen::MatrixXd base_back = lqg.PositionCovariance(std::clamp(
        static_cast<int>(std::lround(back * 19)), 1, 19));
    // bisection on log scale of the standard deviation
    double lo = std::log(1e-3), hi = std::log(1e2);
    for (int it = 0; it < 14; ++it) {
      const double mid = 0.5 * (lo + hi);
      const double risk = WaypointRisk(checker, w.q, std::exp(2 * mid) * base, scaling, context);
      (risk < target_risk ? lo : hi) = mid;
    }
    w.scale = std::exp(0.5 * (lo + hi));
    w.covariance = w.scale * w.scale * base;
    w.approach_covariance = w.scale * w.scale * base_back;
    RiskSettings reference;
    reference.estimator = RiskEstimator::kMonteCarlo;
    reference.samples = o.reference_samples;
    reference.seed = 1000003 + tests.size();  // independent of the mc row's points
    w.reference = WaypointRisk(checker, w.q, w.covariance, reference, context);
    w.reference_stderr = std::sqrt(w.reference * (1 - w.reference) / o.reference_samples);
    if (w.reference < 0.005 || w.reference > 0.5) continue;
    std::fprintf(stderr,
                 "waypoint %2zu: clearance %.1f mm, covariance scale %.3g, reference risk "
                 "%.4f +- %.4f\n",
                 tests.size() + 1, 1e3 * w.clearance, w.scale, w.reference, w.reference_stderr);
    tests.push_back(std::move(w));
  }
  if (tests.empty()) throw Error("bench risk: no test waypoint found in " + o.scene);

  // the estimators
  std::vector<Row> rows;
  // samples: MC/QMC collision checks per waypoint (GH: nodes^dof)
  auto add = [&](const std::string& name, RiskEstimator e, int nodes, bool shortcut,
                 int samples = 0) {
    Row r;
    r.name = name;
    r.settings.estimator = e;
    r.settings.nodes = nodes;
    r.settings.samples = samples;
    r.settings.shortcut = shortcut;
    rows.push_back(r);
  };
  add("gh n=2 (128 nodes)", RiskEstimator::kGaussHermite, 2, true);
  add("gh n=3 (2187 nodes)", RiskEstimator::kGaussHermite, 3, true);
  add("gh n=4 (16384 nodes)", RiskEstimator::kGaussHermite, 4, true);
  add("mc 2187 samples", RiskEstimator::kMonteCarlo, 3, true, 2187);
  add("qmc 2187 samples", RiskEstimator::kQuasiMonteCarlo, 3, true, 2187);
  add("qmc 512 samples", RiskEstimator::kQuasiMonteCarlo, 3, true, 512);
  add("qmc 256 samples", RiskEstimator::kQuasiMonteCarlo, 3, true, 256);
  add("gh n=3, no shortcut", RiskEstimator::kGaussHermite, 3, false);
  for (Row& r : rows) {
    for (const TestWaypoint& w : tests) {
      const TrajectoryRisk risk = Estimate1(checker, w.q, w.covariance, r.settings, context);
      r.error.push_back(std::abs(risk.total - w.reference));
      r.signed_error.push_back(risk.total - w.reference);
      r.seconds.push_back(risk.seconds);
      r.checks += risk.collision_checks;
      r.skipped += risk.skipped_checks;
    }
  }

  // raw c(q) rate, one thread, on draws around the test waypoints
  std::vector<Eigen::VectorXd> draws;
  for (const TestWaypoint& w : tests) {
    const Eigen::MatrixXd l = w.covariance.llt().matrixL();
    const Eigen::MatrixXd y = RandomNormalPoints(dof, 2000, 99);
    for (int j = 0; j < y.cols(); ++j) draws.push_back(w.q + l * y.col(j));
  }
  DataPtr d = robot.MakeData();
  const auto rate_start = Clock::now();
  int colliding = 0;
  for (const auto& q : draws) colliding += checker.InCollision(d.get(), q);
  const double rate = draws.size() / SecondsSince(rate_start);
  // clearance query cost
  const auto distance_start = Clock::now();
  for (const TestWaypoint& w : tests) checker.MinDistance(w.q, 0.3);
  const double distance_seconds = SecondsSince(distance_start) / tests.size();

  // segment risk: the motion from `approach` to the waypoint, continuous mode (gh n=3), and
  // the same two waypoints in discrete mode
  std::vector<double> segment_seconds, segment_risk, segment_over_waypoint, discrete_seconds;
  long segment_checks = 0, segment_skipped = 0;
  for (const TestWaypoint& w : tests) {
    Trajectory trajectory = TimeParameterize({w.approach, w.q}, 0.3);
    RiskSettings s;
    s.estimator = RiskEstimator::kGaussHermite;  // n = 3, as the comment above says
    const TrajectoryRisk c = EstimateTrajectoryRisk(
        checker, trajectory, {w.approach_covariance, w.covariance}, s, context);
    s.mode = RiskMode::kDiscrete;
    const TrajectoryRisk dsc = EstimateTrajectoryRisk(
        checker, trajectory, {w.approach_covariance, w.covariance}, s, context);
    segment_seconds.push_back(c.seconds);
    discrete_seconds.push_back(dsc.seconds);
    segment_risk.push_back(c.segment[0]);
    segment_over_waypoint.push_back(c.segment[0] / std::max(1e-12, c.waypoint[1]));
    segment_checks += c.collision_checks;
    segment_skipped += c.skipped_checks;
  }
  const double total_seconds = SecondsSince(bench_start);

  std::vector<double> references;
  for (const TestWaypoint& w : tests) references.push_back(w.reference);
  auto skip_rate = [](long checks, long skipped) {
    return checks + skipped > 0 ? static_cast<double>(skipped) / (checks + skipped) : 0.0;
  };
  if (o.json) {
    nlohmann::json out = {{"scene", robot.scene_path()},
                          {"waypoints", tests.size()},
                          {"threads", o.threads},
                          {"cores", std::thread::hardware_concurrency()},
                          {"reference_samples", o.reference_samples},
                          {"reference_risk_median", Median(references)},
                          {"reference_risk_min", *std::min_element(references.begin(), references.end())},
                          {"reference_risk_max", *std::max_element(references.begin(), references.end())},
                          {"c_per_s_1_thread", rate},
                          {"draws_colliding_fraction", static_cast<double>(colliding) / draws.size()},
                          {"min_distance_seconds", distance_seconds},
                          {"segment",
                           {{"estimator", "gh n=3"},
                            {"median_seconds_continuous", Median(segment_seconds)},
                            {"median_seconds_discrete", Median(discrete_seconds)},
                            {"median_segment_risk", Median(segment_risk)},
                            {"median_segment_over_end_waypoint", Median(segment_over_waypoint)},
                            {"skip_rate", skip_rate(segment_checks, segment_skipped)}}},
                          {"seconds_total", total_seconds}};
    for (const Row& r : rows) {
      out["estimators"].push_back({{"name", r.name},
                                   {"mean_abs_error", Mean(r.error)},
                                   {"mean_signed_error", Mean(r.signed_error)},
                                   {"median_seconds_per_waypoint", Median(r.seconds)},
                                   {"checks_per_waypoint", static_cast<double>(r.checks) / tests.size()},
                                   {"skip_rate", skip_rate(r.checks, r.skipped)}});
    }
    std::printf("%s\n", out.dump(2).c_str());
    return 0;
  }
  std::printf("risk benchmark: %s, %zu waypoints near obstacles, %d threads (%u cores)\n",
              robot.scene_path().c_str(), tests.size(), o.threads,
              std::thread::hardware_concurrency());
  std::printf("  reference: %d-sample Monte Carlo per waypoint; risks %.3f..%.3f (median %.3f), "
              "mean std error %.4f\n",
              o.reference_samples, *std::min_element(references.begin(), references.end()),
              *std::max_element(references.begin(), references.end()), Median(references),
              [&] {
                double s = 0;
                for (const TestWaypoint& w : tests) s += w.reference_stderr;
                return s / tests.size();
              }());
  std::printf("  %-22s %10s %10s %12s %10s %9s\n", "estimator", "mean|err|", "mean err",
              "ms/waypoint", "checks/wp", "skipped");
  for (const Row& r : rows) {
    std::printf("  %-22s %10.4f %+10.4f %12.2f %10.0f %8.1f%%\n", r.name.c_str(), Mean(r.error),
                Mean(r.signed_error), 1e3 * Median(r.seconds),
                static_cast<double>(r.checks) / tests.size(), 100 * skip_rate(r.checks, r.skipped));
  }
  std::printf("  c(q) rate, 1 thread, on draws around the waypoints: %.0f/s (%.1f us; %.1f%% "
              "colliding); MinDistance: %.1f us\n",
              rate, 1e6 / rate, 100.0 * colliding / draws.size(), 1e6 * distance_seconds);
  std::printf("  segment risk (gh n=3, 8 cm approach to each waypoint): %.2f ms per segment with "
              "both waypoints (discrete: %.2f ms), %.1f%% skipped; median risk %.4f, %.2f x the "
              "end waypoint's\n",
              1e3 * Median(segment_seconds), 1e3 * Median(discrete_seconds),
              100 * skip_rate(segment_checks, segment_skipped), Median(segment_risk),
              Median(segment_over_waypoint));
  std::printf("  times: medians of single runs per waypoint; bench total %.1f s\n", total_seconds);
  return 0;
}

}  // namespace

void AddBenchRiskCommand(CLI::App& bench, Run& run) {
  auto o = std::make_shared<BenchRiskOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "risk",
      "Collision risk estimators (Gauss-Hermite, Monte Carlo, quasi-Monte Carlo) on waypoints "
      "near obstacles: error against a Monte Carlo reference, time, shortcut skip rate");
  AddSceneOption(*cmd, o->scene, o->arm);
  cmd->add_option("--waypoints", o->waypoints, "test waypoints")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--threads", o->threads, "threads for the estimators")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  cmd->add_option("--seed", o->seed, "query sampling and target seed")->capture_default_str();
  cmd->add_option("--reference-samples", o->reference_samples,
                  "Monte Carlo samples of each waypoint's reference")
      ->capture_default_str()
      ->check(CLI::Range(1000, 1000000));
  cmd->add_flag("--json", o->json, "print JSON instead of the table");
  cmd->callback([&run, o] { run = [o] { return RunBenchRisk(*o); }; });
}

}  // namespace pchekov::cli
