// pchekov bench render: frames per second of the off-screen risk-video renderer.
#include <spdlog/fmt/fmt.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <thread>

#include "bench_stats.h"
#include "commands.h"
#include "pchekov/collision.h"
#include "pchekov/io.h"
#include "pchekov/plan_io.h"
#include "pchekov/render.h"

namespace pchekov::cli {
namespace {

struct RenderBenchOptions {
  std::string scene = "pole";
  std::string arm;  // empty: the scene's planning arm
  std::string plan;     // empty: a made-up 20-waypoint plan with covariances
  int runs = 100;       // made-up execution traces drawn in every frame
  int frames = 8;       // frames per measurement, spread over the video
  int repeats = 5;      // measurements per figure; the median is reported
  bool json = false;
};

// a plan from home that swings s0 and e1 by 0.5 rad over 20 waypoints 0.2 s apart, with
// position std 0.03 rad on every joint and risks rising towards the end
PlanFile MadeUpPlan(const Robot& robot) {
  PlanFile plan;
  plan.planner = "p-chekov";
  plan.status = "success";
  Eigen::VectorXd goal = robot.HomeArm();
  goal[0] += 0.5;
  goal[3] -= 0.5;
  plan.trajectory = TimeParameterize(Resample({robot.HomeArm(), goal}, 20), 0.2);
  const int n = plan.trajectory.size();
  for (int t = 0; t < n; ++t) {
    plan.covariance.push_back(Eigen::MatrixXd::Identity(robot.dof(), robot.dof()) * 0.03 * 0.03);
    plan.risk.push_back(1e-4 * std::exp(0.3 * t));
    plan.bound.push_back(0.1 / n);
  }
  plan.risk_settings.mode = RiskMode::kDiscrete;
  plan.chance = 0.1;
  return plan;
}

// traces around the nominal end-effector path, sampled every 10 ms; every tenth run collides
ExecutionResult MadeUpExecutions(const Robot& robot, const PlanFile& plan, int runs) {
  ExecutionResult e;
  e.trace_dt = 0.01;
  DataPtr d = robot.MakeData();
  for (int i = 0; i < runs; ++i) {
    ExecutionRun run;
    run.index = i;
    for (double t = 0; t <= plan.trajectory.duration() + 1e-9; t += e.trace_dt) {
      const Eigen::Vector3d p =
          robot.EndEffectorPose(d.get(), Sample(plan.trajectory, t).q).translation();
      run.end_effector_trace.push_back(
          p + 0.02 * Eigen::Vector3d(std::sin(i + 3 * t), std::cos(2 * i + t), std::sin(5 * t + i)));
    }
    run.collided = i % 10 == 0;
    run.first_collision_time = run.collided ? 0.5 * plan.trajectory.duration() : -1;
    e.runs.push_back(std::move(run));
  }
  return e;
}

// frames per second of `frames` frames spread over the video
double FrameRate(RiskRenderer& renderer, int frames) {
  const auto start = std::chrono::steady_clock::now();
  for (int k = 0; k < frames; ++k) {
    const Image image = renderer.Frame(static_cast<int>(
        static_cast<long>(k) * (renderer.frame_count() - 1) / std::max(1, frames - 1)));
    if (image.rgb.empty()) return 0;
  }
  return frames / SecondsSince(start);
}

int RunRenderBench(const RenderBenchOptions& o) {
  const Robot robot = Robot::Load(ResolveScene(o.scene), o.arm);
  const CollisionChecker checker(robot);
  PlanFile plan;
  if (o.plan.empty()) {
    plan = MadeUpPlan(robot);
  } else {
    plan = PlanFromJson(ReadFile(o.plan), o.plan);
    CheckPlanMatches(plan, robot, o.plan);
  }
  const ExecutionResult executions = MadeUpExecutions(robot, plan, o.runs);
  const RiskPanel panel = PanelOf(plan, o.runs > 0 ? &executions : nullptr);

  struct Row {
    int width, height;
    double setup = 0, ghosts = 0, plain = 0, ratio = 0;
    int ghost_arms = 0;
  };
  std::vector<Row> rows = {{640, 480}, {1280, 720}};
  for (Row& row : rows) {
    RiskVideoSettings with;
    with.width = row.width;
    with.height = row.height;
    RiskVideoSettings without = with;
    without.ghost_axes = 0;
    const auto start = std::chrono::steady_clock::now();
    RiskRenderer ghosts(checker, {panel}, with);
    row.setup = SecondsSince(start);
    RiskRenderer plain(checker, {panel}, without);
    row.ghost_arms = 2 * 2 * with.ghost_axes;  // two cross-faded waypoints at most
    ghosts.Frame(0);  // warm-up: shader compilation
    plain.Frame(0);
    // back-to-back measurements, so that a load spike on this shared machine hits both sides
    std::vector<double> g, p, ratio;
    for (int r = 0; r < o.repeats; ++r) {
      g.push_back(FrameRate(ghosts, o.frames));
      p.push_back(FrameRate(plain, o.frames));
      ratio.push_back(g.back() / p.back());
    }
    row.ghosts = Median(g);
    row.plain = Median(p);
    row.ratio = Median(ratio);
  }

  if (o.json) {
    nlohmann::json out = {{"scene", robot.scene_path()},
                          {"plan", o.plan.empty() ? "made-up" : o.plan},
                          {"waypoints", plan.trajectory.size()},
                          {"runs", o.runs},
                          {"frames", o.frames},
                          {"repeats", o.repeats},
                          {"cores", std::thread::hardware_concurrency()}};
    for (const Row& row : rows) {
      out["sizes"].push_back({{"width", row.width},
                              {"height", row.height},
                              {"setup_s", row.setup},
                              {"fps_with_ghosts", row.ghosts},
                              {"fps_without_ghosts", row.plain},
                              {"ghosts_over_plain", row.ratio}});
    }
    std::printf("%s\n", out.dump(2).c_str());
    return 0;
  }
  std::printf("render benchmark: %s, %s plan (%d waypoints), %d execution traces\n",
              robot.scene_path().c_str(), o.plan.empty() ? "made-up" : o.plan.c_str(),
              plan.trajectory.size(), o.runs);
  std::printf("  risk-video frames (OSMesa llvmpipe, software), medians of %d runs of %d frames "
              "(ratios: of per-run ratios), %u cores\n",
              o.repeats, o.frames, std::thread::hardware_concurrency());
  std::printf("  %-10s %10s %18s %18s %14s\n", "size", "setup", "with ghosts", "without ghosts",
              "with/without");
  for (const Row& row : rows) {
    std::printf("  %-10s %8.2f s %12.2f fps %13.2f fps %14.2f\n",
                fmt::format("{}x{}", row.width, row.height).c_str(), row.setup, row.ghosts,
                row.plain, row.ratio);
  }
  std::printf("  (with ghosts: up to %d translucent ghost arms per frame, at +-2 sigma along 2 "
              "principal axes of two waypoints)\n", rows[0].ghost_arms);
  return 0;
}

}  // namespace

void AddBenchRenderCommand(CLI::App& bench, Run& run) {
  auto o = std::make_shared<RenderBenchOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "render", "Frames per second of risk-video frames at 640x480 and 1280x720, with and without "
                "ghost arms");
  AddSceneOption(*cmd, o->scene, o->arm);
  cmd->add_option("--plan", o->plan, "plan JSON to render (default: a made-up 20-waypoint plan)");
  cmd->add_option("--runs", o->runs, "made-up execution traces drawn in each frame")
      ->capture_default_str()
      ->check(CLI::Range(0, 1000));
  cmd->add_option("--frames", o->frames, "frames per measurement")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--repeats", o->repeats, "measurements per figure (median reported)")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  cmd->add_flag("--json", o->json, "print JSON instead of text");
  cmd->callback([&run, o] { run = [o] { return RunRenderBench(*o); }; });
}

}  // namespace pchekov::cli
