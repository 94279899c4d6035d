// pchekov bench plan: Chekov against OMPL RRTConnect + simplification and TrajOpt from a
// straight line, on the same sampled queries in one run.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "ipopt_solver.h"
#include "qp_solver.h"
#include "bench_stats.h"
#include "commands.h"
#include "pchekov/baseline.h"
#include "pchekov/collision.h"
#include "pchekov/data.h"
#include "pchekov/experiment.h"
#include "pchekov/path.h"
#include "pchekov/planner.h"
#include "pchekov/queries.h"
#include "pchekov/roadmap.h"
#include "pchekov/robot.h"
#include "pchekov/trajopt.h"

namespace pchekov::cli {
namespace {

using Clock = std::chrono::steady_clock;

struct BenchPlanOptions {
  std::string scene = "pole";
  std::string arm;  // empty: the scene's planning arm
  int queries = 20;
  unsigned seed = 1;
  std::string cache_dir;  // empty: DefaultCacheDir()
  RoadmapSettings roadmap;
  ChekovSettings chekov;  // TrajOpt settings shared by the Chekov and TrajOpt rows
  bool json = false;
};

// one method on one query
struct Outcome {
  bool success = false;
  double seconds = 0;      // wall time of the planning call (s)
  double path_length = 0;  // joint-space length (rad), on success
  std::string message;
};

struct Stats {
  int runs = 0, successes = 0;
  double median_success = NAN, p90_success = NAN;  // planning time, successful runs (s)
  double median_all = NAN, p90_all = NAN;          // planning time, all runs (s)
  double median_length = NAN;                      // path length, successful runs (rad)
};

Stats Summarize(const std::vector<Outcome>& outcomes) {
  Stats s;
  std::vector<double> all, ok, lengths;
  for (const Outcome& o : outcomes) {
    ++s.runs;
    all.push_back(o.seconds);
    if (o.success) {
      ++s.successes;
      ok.push_back(o.seconds);
      lengths.push_back(o.path_length);
    }
  }
  s.median_success = Median(ok);
  s.p90_success = P90(ok);
  s.median_all = Median(all);
  s.p90_all = P90(all);
  s.median_length = Median(lengths);
  return s;
}

struct Goals {
  const char* scene = "generic";
  double success = NAN;         // required Chekov success rate (share)
  double median_seconds = NAN;  // required median Chekov planning time (s)
  double paper_seconds = NAN;   // the paper's deterministic Chekov planning time (s)
};

Goals GoalsFor(PaperScenario scenario) {
  switch (scenario) {
    case PaperScenario::kPole:
      return {"pole", 0.95, 0.050, 1.10};
    case PaperScenario::kContainer:
      return {"container", 0.90, 0.100, 1.27};
    case PaperScenario::kNone:
      break;
  }
  return {};
}

const char* Met(bool ok) { return ok ? "met" : "NOT met"; }

// The cost of the cheapest subproblem TrajOpt poses for a query, in each subproblem solver: the
// path-length QP over the interior waypoints with trust-region bounds and velocity rows, without
// collision rows, solved from a perturbed straight line with TrajOpt's options. What a solver
// costs per SCO iteration whatever the obstacles.
struct SubproblemFloor {
  int variables = 0, rows = 0;
  double iterations = NAN;        // per solve
  double ms_per_solve = NAN;      // median over the repeats
  double ms_per_iteration = NAN;  // ms_per_solve / iterations
  double objective = NAN;         // of the last solve
};

constexpr int kFloorRepeats = 21;

ipopt::QuadraticProgram FloorProblem(const Query& q, const TrajOptSettings& s) {
  const int T = s.waypoints, dof = static_cast<int>(q.start.size()), interior = T - 2;
  const auto col = [&](int t, int i) { return (t - 1) * dof + i; };  // t = 1 .. T-2
  ipopt::QuadraticProgram qp;
  const int n = interior * dof;
  qp.c = Eigen::VectorXd::Zero(n);
  qp.x_lower.resize(n);
  qp.x_upper.resize(n);
  qp.x_start.resize(n);
  std::vector<double> lo, hi;
  for (int t = 1; t <= interior; ++t) {
    const Eigen::VectorXd line = q.start + (q.goal - q.start) * t / (T - 1.0);
    for (int i = 0; i < dof; ++i) {
      qp.AddHessian(col(t, i), col(t, i), 4.0);
      if (t < interior) qp.AddHessian(col(t + 1, i), col(t, i), -2.0);
      qp.x_lower[col(t, i)] = line[i] - s.trust_region;
      qp.x_upper[col(t, i)] = line[i] + s.trust_region;
      qp.x_start[col(t, i)] = line[i] + 0.5 * s.trust_region * std::sin(1.0 + t + 3.0 * i);
    }
  }
  if (n > 0) {
    qp.c.head(dof) -= 2 * q.start;
    qp.c.tail(dof) -= 2 * q.goal;
  }
  int row = 0;
  for (int t = 1; t < interior; ++t) {
    for (int i = 0; i < dof; ++i, ++row) {
      qp.AddJacobian(row, col(t + 1, i), 1.0);
      qp.AddJacobian(row, col(t, i), -1.0);
      lo.push_back(-2 * s.trust_region);
      hi.push_back(2 * s.trust_region);
    }
  }
  qp.g_lower = Eigen::Map<Eigen::VectorXd>(lo.data(), row);
  qp.g_upper = Eigen::Map<Eigen::VectorXd>(hi.data(), row);
  return qp;
}

SubproblemFloor MeasureFloor(ipopt::QuadraticProgram qp, bool use_ipopt, int repeats) {
  SubproblemFloor f;
  f.variables = qp.num_variables();
  f.rows = qp.num_constraints();
  if (f.variables == 0) return f;
  std::vector<double> ms;
  int iterations = 0;
  for (int k = 0; k < repeats; ++k) {
    const auto t0 = Clock::now();
    const ipopt::Result r = use_ipopt ? ipopt::Solve(qp, ipopt::StepOptions()) : qp::Solve(qp);
    ms.push_back(1e3 * SecondsSince(t0));
    iterations += r.iterations;
    f.objective = r.objective;
  }
  f.iterations = static_cast<double>(iterations) / repeats;
  f.ms_per_solve = Median(ms);
  f.ms_per_iteration = f.iterations > 0 ? f.ms_per_solve / f.iterations : NAN;
  return f;
}

int RunBenchPlan(const BenchPlanOptions& o) {
  const Robot robot = Robot::Load(ResolveScene(o.scene), o.arm);
  const CollisionChecker checker(robot);
  const unsigned cores = std::thread::hardware_concurrency();
  const Goals goals = GoalsFor(PaperScenarioOf(robot));

  // setup, timed apart from planning
  const auto roadmap_start = Clock::now();
  const Roadmap roadmap = Roadmap::LoadOrBuild(
      checker, o.roadmap, o.cache_dir.empty() ? DefaultCacheDir() : o.cache_dir);
  const double roadmap_seconds = SecondsSince(roadmap_start);
  std::fprintf(stderr, "roadmap: %d milestones, %d edges, loaded or built in %.2f s\n",
               roadmap.size(), roadmap.edge_count(), roadmap_seconds);
  const auto queries_start = Clock::now();
  const std::vector<Query> queries = SampleQueries(checker, o.queries, o.seed);
  const double queries_seconds = SecondsSince(queries_start);
  std::fprintf(stderr, "queries: %d sampled with seed %u in %.2f s\n", o.queries, o.seed,
               queries_seconds);

  // each method with the planner's settings (defaults unless --waypoints / --whole-nlp)
  const ChekovSettings chekov_settings = o.chekov;
  const Chekov chekov(checker, roadmap, chekov_settings);
  const RrtConnectSettings rrt_settings;
  const TrajOptSettings trajopt_settings = chekov_settings.trajopt;

  const char* names[] = {"chekov", "rrtconnect", "trajopt"};
  const char* labels[] = {"Chekov (roadmap + TrajOpt)", "RRTConnect + simplify",
                          "TrajOpt, straight-line seed"};
  std::vector<std::vector<Outcome>> outcomes(3);
  // where Chekov's planning time went, summed over the queries (s), and its subproblem
  // solver's iterations
  double chekov_total = 0, chekov_subproblems = 0, chekov_distances = 0, chekov_edges = 0;
  long qp_iterations = 0, sco_iterations = 0;
  for (int i = 0; i < o.queries; ++i) {
    const Query& q = queries[i];
    Outcome c, r, t;
    {
      const auto t0 = Clock::now();
      const PlanResult p = chekov.Plan(q.start, q.goal);
      c.seconds = SecondsSince(t0);
      c.success = p.status == PlanStatus::kSuccess;
      c.message = c.success ? p.message : ToString(p.status) + ": " + p.message;
      if (c.success) c.path_length = PathLength(p.trajectory.q);
      chekov_total += c.seconds;
      chekov_subproblems += p.timings.trajopt_subproblems;
      chekov_distances += p.timings.trajopt_distances;
      chekov_edges += p.timings.trajopt_edge_checks;
      qp_iterations += p.qp_iterations;
      sco_iterations += p.trajopt_iterations;
    }
    {
      const auto t0 = Clock::now();
      const RrtConnectResult p = PlanRrtConnect(checker, q.start, q.goal, rrt_settings);
      r.seconds = SecondsSince(t0);
      r.success = p.success;
      r.message = p.message;
      if (r.success) r.path_length = PathLength(p.path);
    }
    {
      TrajOptProblem problem;
      problem.start = q.start;
      problem.goal = q.goal;
      problem.seed = {q.start, q.goal};
      const auto t0 = Clock::now();
      const TrajOptResult p = SolveTrajOpt(checker, problem, trajopt_settings);
      t.seconds = SecondsSince(t0);
      t.success = p.status == TrajOptStatus::kSuccess;
      t.message = ToString(p.status) + (p.message.empty() ? "" : ": " + p.message);
      if (t.success) t.path_length = PathLength(p.trajectory.q);
    }
    std::fprintf(stderr,
                 "query %2d/%d: chekov %s %.3f s | rrtconnect %s %.3f s | trajopt %s %.3f s\n",
                 i + 1, o.queries, c.success ? "ok  " : "FAIL", c.seconds,
                 r.success ? "ok  " : "FAIL", r.seconds, t.success ? "ok  " : "FAIL", t.seconds);
    outcomes[0].push_back(c);
    outcomes[1].push_back(r);
    outcomes[2].push_back(t);
  }
  std::vector<Stats> stats;
  for (const auto& v : outcomes) stats.push_back(Summarize(v));
  const Stats& ch = stats[0];
  const double chekov_rate = static_cast<double>(ch.successes) / std::max(1, ch.runs);
  const bool have_goals = !std::isnan(goals.success);

  const auto share = [&](double part) { return chekov_total > 0 ? part / chekov_total : NAN; };
  const double ms_per_qp_iteration =
      qp_iterations > 0 ? 1e3 * chekov_subproblems / qp_iterations : NAN;
  const double subproblems_per_query = static_cast<double>(sco_iterations) / o.queries;
  // both solvers on the same floor problem; the first is the one the planner used
  const bool planner_ipopt = trajopt_settings.ipopt_subproblems;
  std::vector<SubproblemFloor> floors(2);
  if (!queries.empty()) {
    const ipopt::QuadraticProgram floor_qp = FloorProblem(queries[0], trajopt_settings);
    floors[0] = MeasureFloor(floor_qp, planner_ipopt, kFloorRepeats);
    floors[1] = MeasureFloor(floor_qp, !planner_ipopt, kFloorRepeats);
  }
  const char* solver_names[] = {planner_ipopt ? "ipopt" : "interior_point",
                                planner_ipopt ? "interior_point" : "ipopt"};
  nlohmann::json subproblem_floor = {{"variables", floors[0].variables},
                                     {"rows", floors[0].rows},
                                     {"chekov_subproblems_per_query", subproblems_per_query}};
  for (int k = 0; k < 2; ++k) {
    subproblem_floor[solver_names[k]] = {
        {"iterations_per_solve", Number(floors[k].iterations)},
        {"ms_per_solve", Number(floors[k].ms_per_solve)},
        {"ms_per_iteration", Number(floors[k].ms_per_iteration)},
        {"objective", Number(floors[k].objective)},
        {"ms_per_query_at_floor", Number(subproblems_per_query * floors[k].ms_per_solve)}};
  }
  const nlohmann::json chekov_split = {
      {"subproblem_solver", solver_names[0]},
      {"subproblems_share", Number(share(chekov_subproblems))},
      {"distances_share", Number(share(chekov_distances))},
      {"edge_checks_share", Number(share(chekov_edges))},
      {"qp_iterations_per_query", static_cast<double>(qp_iterations) / o.queries},
      {"ms_per_qp_iteration", Number(ms_per_qp_iteration)}};

  if (o.json) {
    nlohmann::json out = {{"scene", robot.scene_path()},
                          {"chekov_time_split", chekov_split},
                          {"subproblem_floor", subproblem_floor},
                          {"scene_kind", goals.scene},
                          {"queries", o.queries},
                          {"seed", o.seed},
                          {"cores", cores},
                          {"roadmap",
                           {{"nodes", roadmap.size()},
                            {"edges", roadmap.edge_count()},
                            {"load_or_build_seconds", roadmap_seconds}}},
                          {"query_sampling_seconds", queries_seconds}};
    out["goals"] = {{"chekov_success_rate", Number(goals.success)},
                    {"chekov_median_seconds", Number(goals.median_seconds)},
                    {"paper_deterministic_chekov_seconds", Number(goals.paper_seconds)}};
    for (int m = 0; m < 3; ++m) {
      const Stats& s = stats[m];
      nlohmann::json per_query = nlohmann::json::array();
      for (const Outcome& x : outcomes[m]) {
        per_query.push_back({{"success", x.success},
                             {"seconds", x.seconds},
                             {"path_length", x.success ? Number(x.path_length) : nlohmann::json()},
                             {"message", x.message}});
      }
      out["methods"][names[m]] = {
          {"label", labels[m]},
          {"runs", s.runs},
          {"successes", s.successes},
          {"success_rate", static_cast<double>(s.successes) / std::max(1, s.runs)},
          {"median_seconds_successful", Number(s.median_success)},
          {"p90_seconds_successful", Number(s.p90_success)},
          {"median_seconds_all", Number(s.median_all)},
          {"p90_seconds_all", Number(s.p90_all)},
          {"median_path_length_rad", Number(s.median_length)},
          {"runs_detail", per_query}};
    }
    std::printf("%s\n", out.dump(2).c_str());
    return 0;
  }

  std::printf("planning benchmark: %s (%s scene), %d queries (seed %d), %u cores\n",
              robot.scene_path().c_str(), goals.scene, o.queries, static_cast<int>(o.seed), cores);
  std::printf(
      "  roadmap: %d milestones, %d edges; loaded or built in %.2f s (not in planning "
      "times)\n",
      roadmap.size(), roadmap.edge_count(), roadmap_seconds);
  std::printf("  %-28s %8s %10s %10s %10s %10s %9s\n", "method", "success", "med_ok_s", "p90_ok_s",
              "med_all_s", "p90_all_s", "len_rad");
  for (int m = 0; m < 3; ++m) {
    const Stats& s = stats[m];
    std::printf("  %-28s %3d/%-3d %10.3f %10.3f %10.3f %10.3f %9.3f\n", labels[m], s.successes,
                s.runs, s.median_success, s.p90_success, s.median_all, s.p90_all, s.median_length);
  }
  std::printf(
      "  times are wall-clock seconds per planning call on this machine (%u cores); "
      "med/p90 over the successful (ok) and all runs; len_rad: median joint-space path "
      "length of successful runs\n",
      cores);
  const char* solver_labels[] = {planner_ipopt ? "Ipopt" : "interior-point",
                                 planner_ipopt ? "interior-point" : "Ipopt"};
  std::printf(
      "  Chekov's time: %.0f%% subproblems (%s solver: %.1f iterations per query, %.3f ms "
      "each), %.0f%% distance linearizations, %.0f%% edge checks\n",
      100 * share(chekov_subproblems), solver_labels[0],
      static_cast<double>(qp_iterations) / o.queries, ms_per_qp_iteration,
      100 * share(chekov_distances), 100 * share(chekov_edges));
  std::printf(
      "  subproblem floor: TrajOpt's subproblem without collision rows (%d variables, %d "
      "velocity rows), median of %d solves:\n",
      floors[0].variables, floors[0].rows, kFloorRepeats);
  for (int k = 0; k < 2; ++k) {
    std::printf(
        "    %-15s %3.0f iterations, %7.3f ms per solve (%.3f ms per iteration), objective "
        "%.9g; Chekov's %.1f subproblems per query cost %.1f ms at that rate\n",
        solver_labels[k], floors[k].iterations, floors[k].ms_per_solve, floors[k].ms_per_iteration,
        floors[k].objective, subproblems_per_query, subproblems_per_query * floors[k].ms_per_solve);
  }
  std::printf(
      "    Ipopt / interior-point time per solve: %.1fx\n",
      floors[planner_ipopt ? 0 : 1].ms_per_solve / floors[planner_ipopt ? 1 : 0].ms_per_solve);
  if (have_goals) {
    std::printf(
        "  goals (%s): Chekov success >= %.0f%%: %.0f%% %s; median Chekov time <= %.0f "
        "ms: %.1f ms successful runs %s, %.1f ms all runs %s\n",
        goals.scene, 100 * goals.success, 100 * chekov_rate, Met(chekov_rate >= goals.success),
        1e3 * goals.median_seconds, 1e3 * ch.median_success,
        Met(ch.median_success <= goals.median_seconds), 1e3 * ch.median_all,
        Met(ch.median_all <= goals.median_seconds));
    std::printf("  paper's deterministic Chekov (%s): %.2f s (their machine)\n", goals.scene,
                goals.paper_seconds);
  } else {
    std::printf("  goals: none for a generic scene (pole and container only)\n");
  }
  return 0;
}

}  // namespace

void AddBenchPlanCommand(CLI::App& bench, Run& run) {
  auto o = std::make_shared<BenchPlanOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "plan",
      "Chekov, OMPL RRTConnect + simplification, and TrajOpt from a straight line on "
      "the same sampled queries: success rate, planning time median/p90, path length, and "
      "where Chekov's time goes (Ipopt subproblems, distances, edge checks)");
  AddSceneOption(*cmd, o->scene, o->arm);
  cmd->add_option("--queries", o->queries, "sampled start/goal queries")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--seed", o->seed, "query sampling seed")->capture_default_str();
  cmd->add_option("--roadmap-nodes", o->roadmap.nodes, "roadmap milestones")
      ->capture_default_str()
      ->check(CLI::Range(10, 1000000));
  cmd->add_option("--cache-dir", o->cache_dir,
                  "roadmap cache folder (default: $PCHEKOV_CACHE_DIR, else "
                  "$XDG_CACHE_HOME/pchekov or ~/.cache/pchekov)");
  cmd->add_option("--waypoints", o->chekov.trajopt.waypoints, "TrajOpt waypoints T")
      ->capture_default_str()
      ->check(CLI::Range(3, 1000));
  cmd->add_flag("--whole-nlp", o->chekov.trajopt.whole_nlp,
                "TrajOpt as one nonlinear program in Ipopt instead of sequential convex steps");
  AddSubproblemSolverOption(*cmd, o->chekov.trajopt);
  cmd->add_flag("--json", o->json, "print JSON instead of the table");
  cmd->callback([&run, o] { run = [o] { return RunBenchPlan(*o); }; });
}

}  // namespace pchekov::cli
