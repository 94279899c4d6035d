// pchekov bench execute: simulated seconds per CPU second of the executor, where a physics
// step's time goes, and executions per second on all threads.
#include <time.h>

#include <algorithm>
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
#include "pchekov/error.h"
#include "pchekov/executor.h"
#include "pchekov/io.h"
#include "pchekov/lqg.h"
#include "pchekov/path.h"
#include "pchekov/robot.h"

namespace pchekov::cli {
namespace {

struct BenchExecuteOptions {
  std::string scene = "pole";
  std::string arm;  // empty: the scene's planning arm
  std::string goal;  // empty: home with every joint 0.3 rad nearer the middle of its range
  int runs = 8;      // executions per measurement
  int repeats = 3;   // measurements per figure; the median is reported
  int threads = std::max(1u, std::thread::hardware_concurrency());
  std::uint64_t seed = 1;
  bool json = false;
};


double CpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

double WallSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Figure {
  double sim_per_cpu = 0;   // simulated s per CPU s (real-time factor per core)
  double sim_per_wall = 0;  // simulated s per wall s
  double runs_per_s = 0;    // executions per wall s
};

Figure Measure(const Robot& robot, const Trajectory& nominal, const NoiseModel& noise,
               const LqgResult& lqg, const ExecutionSettings& settings, int threads) {
  const double cpu0 = CpuSeconds(), wall0 = WallSeconds();
  const ExecutionResult e = Execute(robot, nominal, noise, lqg, settings, nullptr, {threads});
  const double cpu = CpuSeconds() - cpu0, wall = WallSeconds() - wall0;
  double simulated = 0;
  for (const ExecutionRun& r : e.runs) simulated += r.end_time;
  return {simulated / cpu, simulated / wall, settings.runs / wall};
}

// microseconds per call of f over the nominal trajectory's physics states
template <typename F>
double PerCall(int count, F f) {
  const double cpu0 = CpuSeconds();
  for (int i = 0; i < count; ++i) f(i);
  return 1e6 * (CpuSeconds() - cpu0) / count;
}

int RunBenchExecute(const BenchExecuteOptions& o) {
  const Robot robot = Robot::Load(ResolveScene(o.scene), o.arm);
  const CollisionChecker checker(robot);
  const Eigen::VectorXd start = robot.HomeArm();
  Eigen::VectorXd goal = start;
  if (o.goal.empty()) {
    const Eigen::VectorXd middle = 0.5 * (robot.lower_limits() + robot.upper_limits());
    goal += (middle - start).cwiseMax(-0.3).cwiseMin(0.3);
  } else {
    goal = ParseVector(o.goal, "--goal");
  }
  robot.CheckConfiguration(goal, "--goal");
  const EdgeCheck edge = checker.CheckEdge(start, goal, 0.005);
  if (!edge.valid) throw Error("bench execute: the straight path from home to --goal collides");
  // a typical plan: 20 waypoints 0.1 s apart
  const Trajectory nominal = TimeParameterize(Resample({start, goal}, 20), 0.1);
  const NoiseModel noise = robot.noise();
  const LqgResult lqg = ComputeLqgMp(robot, nominal, noise);

  ExecutionSettings base;
  base.runs = o.runs;
  base.seed = o.seed;
  struct Row {
    const char* name;
    ExecutionSettings settings;
    int threads = 1;
    std::vector<Figure> figures;
  };
  std::vector<Row> rows(4, {"", base, 1, {}});
  rows[0].name = "executor (default: contacts detected, free steps skipped)";
  rows[1].name = "executor, contact check at every step";
  rows[1].settings.skip_free_steps = false;
  rows[2].name = "executor, contact forces simulated";
  rows[2].settings.contact_forces = true;
  rows[3].name = "executor (default), all threads";
  rows[3].threads = o.threads;
  rows[3].settings.runs = std::max(o.runs, 2 * o.threads);
  // rows interleaved per repeat, so that load spikes on a shared machine hit all of them
  for (int r = 0; r < o.repeats; ++r) {
    for (Row& row : rows) {
      row.figures.push_back(Measure(robot, nominal, noise, lqg, row.settings, row.threads));
    }
  }
  auto median = [](const Row& row, double Figure::*field) {
    std::vector<double> v;
    for (const Figure& f : row.figures) v.push_back(f.*field);
    return Median(v);
  };

  // where a step's time goes, over the nominal trajectory's states
  const Executor executor(robot, nominal, noise, lqg, base);
  const mjModel* physics = executor.physics_model();  // contacts off
  const mjModel* m = robot.model();                   // contacts on
  ModelPtr distance(mj_copyModel(nullptr, m), mj_deleteModel);
  for (int g = 0; g < m->ngeom; ++g) {
    distance->geom_margin[g] = base.skip_distance;
    distance->geom_gap[g] = base.skip_distance;
  }
  DataPtr d = executor.MakeData();
  const int states = 2000;
  std::vector<Eigen::VectorXd> qs;
  for (int i = 0; i < states; ++i) qs.push_back(Sample(nominal, nominal.duration() * i / states).q);
  auto set = [&](int i) {
    robot.SetArm(d.get(), qs[i]);
    mju_zero(d->qvel, m->nv);
  };
  std::vector<double> t_step_off, t_step_on, t_inverse, t_collision, t_distance, t_kinematics;
  for (int r = 0; r < o.repeats; ++r) {
    t_step_off.push_back(PerCall(states, [&](int i) {
      set(i);
      mj_step1(physics, d.get());
      mj_step2(physics, d.get());
    }));
    t_step_on.push_back(PerCall(states, [&](int i) {
      set(i);
      mj_step(m, d.get());
    }));
    t_inverse.push_back(PerCall(states, [&](int i) {
      set(i);
      mj_inverse(m, d.get());
    }));
    t_kinematics.push_back(PerCall(states, [&](int i) {
      set(i);
      mj_kinematics(m, d.get());
    }));
    t_collision.push_back(PerCall(states, [&](int i) {
      set(i);
      mj_kinematics(m, d.get());
      mj_collision(m, d.get());
    }));
    t_distance.push_back(PerCall(states, [&](int i) {
      set(i);
      mj_kinematics(m, d.get());
      mj_collision(distance.get(), d.get());
    }));
  }
  const double kin = Median(t_kinematics);
  const double h = executor.physics_timestep();

  if (o.json) {
    nlohmann::json out = {{"scene", robot.scene_path()},
                          {"cores", std::thread::hardware_concurrency()},
                          {"threads", o.threads},
                          {"runs", o.runs},
                          {"repeats", o.repeats},
                          {"duration", nominal.duration()},
                          {"physics_timestep", h},
                          {"per_step_us",
                           {{"mj_step1_2_contacts_off", Median(t_step_off)},
                            {"mj_step_contacts_on", Median(t_step_on)},
                            {"mj_inverse", Median(t_inverse)},
                            {"mj_kinematics", kin},
                            {"mj_collision_margin_0", Median(t_collision) - kin},
                            {"mj_collision_margin_skip", Median(t_distance) - kin}}}};
    nlohmann::json list = nlohmann::json::array();
    for (const Row& row : rows) {
      list.push_back({{"name", row.name},
                      {"threads", row.threads},
                      {"runs", row.settings.runs},
                      {"realtime_per_core", median(row, &Figure::sim_per_cpu)},
                      {"realtime_wall", median(row, &Figure::sim_per_wall)},
                      {"executions_per_s", median(row, &Figure::runs_per_s)}});
    }
    out["rows"] = std::move(list);
    std::printf("%s\n", out.dump(2).c_str());
    return 0;
  }
  std::printf("execute benchmark: %s, %u cores\n", robot.scene_path().c_str(),
              std::thread::hardware_concurrency());
  std::printf(
      "  plan: home -> goal, 20 waypoints, dt 0.1 s, %.1f s; physics step %.4f s; default "
      "noise; medians of %d measurements\n",
      nominal.duration(), h, o.repeats);
  std::printf("  %-58s %7s %12s %12s %10s\n", "", "threads", "sim s/CPU s", "sim s/wall s",
              "runs/s");
  for (const Row& row : rows) {
    std::printf("  %-58s %7d %11.0fx %11.0fx %10.1f\n", row.name, row.threads,
                median(row, &Figure::sim_per_cpu), median(row, &Figure::sim_per_wall),
                median(row, &Figure::runs_per_s));
  }
  std::printf("  goal: >= 200x real time per core (sim s/CPU s, 1 thread)\n");
  std::printf("  CPU time per call, 1 thread (%d trajectory states):\n", states);
  std::printf("    %-52s %8.2f us\n", "mj_step1 + mj_step2, contacts off (executor physics)",
              Median(t_step_off));
  std::printf("    %-52s %8.2f us\n", "mj_step, contacts on", Median(t_step_on));
  std::printf("    %-52s %8.2f us\n", "mj_inverse (unused: docs/algorithms.md)", Median(t_inverse));
  std::printf("    %-52s %8.2f us\n", "mj_kinematics", kin);
  std::printf("    %-52s %8.2f us\n", "mj_collision, margin 0 (beyond kinematics)",
              Median(t_collision) - kin);
  std::printf("    %-52s %8.2f us\n", "mj_collision, skip-distance margin (beyond kinematics)",
              Median(t_distance) - kin);
  std::printf("    real-time budget at 200x: %.2f us per step\n", 1e6 * h / 200);
  return 0;
}

}  // namespace

void AddBenchExecuteCommand(CLI::App& bench, Run& run) {
  auto o = std::make_shared<BenchExecuteOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "execute",
      "Simulated seconds per CPU second of the executor on a typical plan (goal: 200x "
      "real time per core), executions per second, and the cost of its MuJoCo calls");
  AddSceneOption(*cmd, o->scene, o->arm);
  cmd->add_option("--goal", o->goal,
                  "goal configuration, one value per planning joint in rad (default: home with "
                  "every joint 0.3 rad nearer the middle of its range)");
  cmd->add_option("--runs", o->runs, "executions per measurement")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--repeats", o->repeats, "measurements per figure (median reported)")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  cmd->add_option("--threads", o->threads, "threads for the all-threads row")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  cmd->add_option("--seed", o->seed, "batch seed")->capture_default_str();
  cmd->add_flag("--json", o->json, "print JSON instead of text");
  cmd->callback([&run, o] { run = [o] { return RunBenchExecute(*o); }; });
}

}  // namespace pchekov::cli
