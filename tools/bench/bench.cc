// pchekov bench: benchmarks that print figures (medians and ratios from one run).
#include <spdlog/fmt/fmt.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include "bench_stats.h"
#include "commands.h"
#include "pchekov/collision.h"
#include "pchekov/robot.h"

namespace pchekov::cli {
namespace {

struct CollisionBenchOptions {
  std::string scene = "pole";
  std::string arm;  // empty: the scene's planning arm
  int configs = 20000;  // random configurations per measurement
  int repeats = 9;      // measurements per figure; the median is reported
  int threads = std::max(1u, std::thread::hardware_concurrency());
  unsigned seed = 1;
  bool json = false;
};

// configurations per second of `check(config index, thread index)` over all configurations,
// split into contiguous blocks over `threads` threads
template <typename Check>
double Rate(int n, int threads, Check check) {
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&, t] {
      for (int i = t * n / threads; i < (t + 1) * n / threads; ++i) check(i, t);
    });
  }
  for (auto& th : pool) th.join();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return n / seconds;
}

int RunCollisionBench(const CollisionBenchOptions& o) {
  const Robot robot = Robot::Load(ResolveScene(o.scene), o.arm);
  const CollisionChecker checker(robot);
  const mjModel* m = robot.model();
  std::mt19937_64 rng(o.seed);
  std::vector<Eigen::VectorXd> configs(o.configs);
  for (auto& q : configs) {
    q.resize(robot.dof());
    for (int i = 0; i < robot.dof(); ++i) {
      q[i] = std::uniform_real_distribution<double>(robot.lower_limits()[i],
                                                    robot.upper_limits()[i])(rng);
    }
  }
  std::vector<DataPtr> datas;
  for (int t = 0; t < o.threads; ++t) datas.push_back(robot.MakeData());
  std::atomic<int> colliding{0};

  auto raw = [&](int i, int t) {
    mjData* d = datas[t].get();
    for (int k = 0; k < robot.dof(); ++k) d->qpos[robot.qpos_address()[k]] = configs[i][k];
    mj_kinematics(m, d);
    mj_collision(m, d);
  };
  auto indicator = [&](int i, int) { colliding += checker.InCollision(configs[i]); };

  // the ratios are medians of per-repeat ratios of back-to-back runs, so that a load spike on
  // this shared machine hits both sides of a ratio or neither
  std::vector<double> raw1, c1, raw_all, c_all, ratio, speedup;
  for (int r = 0; r < o.repeats; ++r) {
    colliding = 0;
    raw1.push_back(Rate(o.configs, 1, raw));
    c1.push_back(Rate(o.configs, 1, indicator));
    raw_all.push_back(Rate(o.configs, o.threads, raw));
    c_all.push_back(Rate(o.configs, o.threads, indicator));
    ratio.push_back(c1.back() / raw1.back());
    speedup.push_back(c_all.back() / c1.back());
  }
  // the free configurations alone: c(q) cannot stop early there, and the risk estimate's
  // distance queries (MinDistance with a capped query distance) run on them
  std::vector<Eigen::VectorXd> free;
  for (const auto& q : configs) {
    if (!checker.InCollision(q)) free.push_back(q);
  }
  const int n_free = static_cast<int>(free.size());
  const std::vector<double> caps = {0.02, 0.05, 0.1, 0.3};
  std::vector<std::vector<double>> free_rates(1 + caps.size());
  for (int r = 0; r < o.repeats && n_free > 0; ++r) {
    free_rates[0].push_back(
        Rate(n_free, 1, [&](int i, int t) { colliding += checker.InCollision(datas[t].get(), free[i]); }));
    for (size_t c = 0; c < caps.size(); ++c) {
      free_rates[c + 1].push_back(Rate(n_free, 1, [&](int i, int t) {
        checker.MinDistance(datas[t].get(), free[i], caps[c]);
      }));
    }
  }
  std::vector<double> free_rate;
  for (const auto& rates : free_rates) free_rate.push_back(rates.empty() ? 0.0 : Median(rates));
  const double r1 = Median(raw1), i1 = Median(c1), rall = Median(raw_all), iall = Median(c_all);
  const double c_over_raw = Median(ratio), thread_speedup = Median(speedup);
  const double fraction = static_cast<double>(colliding) / o.configs / 2;

  if (o.json) {
    nlohmann::json out = {{"scene", robot.scene_path()},
                          {"configs", o.configs},
                          {"repeats", o.repeats},
                          {"threads", o.threads},
                          {"cores", std::thread::hardware_concurrency()},
                          {"colliding_fraction", fraction},
                          {"raw_per_s_1_thread", r1},
                          {"c_per_s_1_thread", i1},
                          {"raw_per_s_all_threads", rall},
                          {"c_per_s_all_threads", iall},
                          {"c_over_raw_1_thread", c_over_raw},
                          {"c_thread_speedup", thread_speedup},
                          {"pairs", checker.pair_count()},
                          {"free_configs", n_free},
                          {"c_per_s_free_1_thread", free_rate[0]}};
    for (size_t c = 0; c < caps.size(); ++c) {
      out["min_distance_per_s_free_1_thread"][fmt::format("{:g}", caps[c])] = free_rate[c + 1];
    }
    std::printf("%s\n", out.dump(2).c_str());
    return 0;
  }
  std::printf("collision benchmark: %s\n", robot.scene_path().c_str());
  std::printf("  %d random arm configurations within limits (%.1f%% in collision), medians of %d "
              "runs (ratios: of per-run ratios), %u cores\n",
              o.configs, 100 * fraction, o.repeats, std::thread::hardware_concurrency());
  std::printf("  %-44s %12s %12s\n", "", "1 thread", fmt::format("{} threads", o.threads).c_str());
  std::printf("  %-44s %10.0f/s %10.0f/s\n", "raw mj_kinematics + mj_collision", r1, rall);
  std::printf("  %-44s %10.0f/s %10.0f/s\n", "c(q) = CollisionChecker::InCollision", i1, iall);
  std::printf("  %-44s %11.3f\n", "c(q) / raw, 1 thread (goal >= 0.90)", c_over_raw);
  std::printf("  %-44s %11.3f\n", "c(q) all threads / 1 thread (goal >= 1.8)", thread_speedup);
  std::printf("  %-44s %10.2f us\n", "time per c(q), 1 thread", 1e6 / i1);
  std::printf("  on the %d free configurations (%d arm geom pairs tested), 1 thread:\n", n_free,
              checker.pair_count());
  std::printf("  %-44s %10.2f us\n", "c(q)", 1e6 / free_rate[0]);
  for (size_t c = 0; c < caps.size(); ++c) {
    const std::string label = fmt::format("MinDistance, query distance {:.2f} m", caps[c]);
    std::printf("  %-44s %10.2f us\n", label.c_str(), 1e6 / free_rate[c + 1]);
  }
  return 0;
}

}  // namespace

void AddBenchCommand(CLI::App& app, Run& run) {
  CLI::App* bench = app.add_subcommand("bench", "Benchmarks: print figures from one run");
  bench->require_subcommand(1);

  auto co = std::make_shared<CollisionBenchOptions>();
  CLI::App* collision = bench->add_subcommand(
      "collision", "Rate of c(q) on one and on all threads against raw mj_kinematics + "
                   "mj_collision on the same configurations");
  AddSceneOption(*collision, co->scene, co->arm);
  collision->add_option("--configs", co->configs, "random configurations per measurement")
      ->capture_default_str()
      ->check(CLI::Range(100, 10000000));
  collision->add_option("--repeats", co->repeats, "measurements per figure (median reported)")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  collision->add_option("--threads", co->threads, "threads for the parallel figure")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  collision->add_option("--seed", co->seed, "random seed")->capture_default_str();
  collision->add_flag("--json", co->json, "print JSON instead of text");
  collision->callback([&run, co] { run = [co] { return RunCollisionBench(*co); }; });
  AddBenchPlanCommand(*bench, run);
  AddBenchRiskCommand(*bench, run);
  AddBenchPChekovCommand(*bench, run);
  AddBenchExecuteCommand(*bench, run);
  AddBenchRenderCommand(*bench, run);
}

}  // namespace pchekov::cli
