// pchekov render: risk videos and still summaries of plans and their executions (OSMesa).
#include <spdlog/fmt/fmt.h>
#include <sys/stat.h>

#include <chrono>
#include <cstdio>
#include <optional>

#include "commands.h"
#include "pchekov/collision.h"
#include "pchekov/error.h"
#include "pchekov/io.h"
#include "pchekov/execution_io.h"
#include "pchekov/plan_io.h"
#include "pchekov/render.h"

namespace pchekov::cli {
namespace {

struct RenderOptions {
  std::string scene;  // empty: the plan's scene
  std::string arm;    // empty: the plan's arm
  std::string plan, exec, compare, compare_exec;
  std::string out;  // empty: renders/<plan name>.mp4
  RiskVideoSettings video;
};

std::string Stem(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
  const size_t dot = name.find_last_of('.');
  return dot == std::string::npos || dot == 0 ? name : name.substr(0, dot);
}

int RunRender(const RenderOptions& o) {
  const PlanFile plan = PlanFromJson(ReadFile(o.plan), o.plan);
  const Robot robot = LoadPlanRobot(plan, o.scene, o.arm);
  std::string out = o.out;
  if (out.empty()) {
    ::mkdir("renders", 0755);  // the default folder, made when missing
    out = "renders/" + Stem(o.plan) + ".mp4";
  }
  const RenderOutput output = RenderOutput::FromPath(out);

  // inputs: each must match the scene
  CheckPlanMatches(plan, robot, o.plan);
  std::optional<ExecutionFile> exec, compare_exec;
  std::optional<PlanFile> compare;
  if (!o.exec.empty()) {
    exec = ExecutionFromJson(ReadFile(o.exec), o.exec);
    CheckExecutionMatches(*exec, robot, o.exec);
  }
  if (!o.compare.empty()) {
    compare = PlanFromJson(ReadFile(o.compare), o.compare);
    CheckPlanMatches(*compare, robot, o.compare);
  }
  if (!o.compare_exec.empty()) {
    if (!compare) throw Error("--compare-exec: needs --compare");
    compare_exec = ExecutionFromJson(ReadFile(o.compare_exec), o.compare_exec);
    CheckExecutionMatches(*compare_exec, robot, o.compare_exec);
  }

  const CollisionChecker checker(robot);
  std::vector<RiskPanel> panels = {PanelOf(plan, exec ? &*exec : nullptr)};
  if (compare) panels.push_back(PanelOf(*compare, compare_exec ? &*compare_exec : nullptr));
  const auto start = std::chrono::steady_clock::now();
  RiskRenderer renderer(checker, panels, o.video);
  fmt::print(stderr, "render: {} frames ({:.2f} s at {:g} fps), {}x{}, camera {}\n",
             renderer.frame_count(), renderer.duration(), o.video.fps, o.video.width,
             o.video.height, o.video.camera);
  int reported = 0;
  WriteRiskVideo(renderer, output, [&](int done, int total) {
    // about ten progress lines
    if (done == total || done * 10 / total > reported) {
      reported = done * 10 / total;
      const double s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      fmt::print(stderr, "render: frame {} / {} ({:.1f} s)\n", done, total, s);
    }
  });
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  fmt::print("wrote {} ({} frames, {}x{}, {:g} fps) and {} in {:.1f} s\n", output.video,
             renderer.frame_count(), o.video.width, o.video.height, o.video.fps, output.summary,
             seconds);
  return 0;
}

}  // namespace

void AddRenderCommand(CLI::App& app, Run& run) {
  auto o = std::make_shared<RenderOptions>();
  CLI::App* cmd = app.add_subcommand(
      "render", "Render a plan's risk video (nominal motion, ghost arms at about 2 sigma tinted "
                "by collision, the per-waypoint risk against its bound, execution traces) and a "
                "still summary beside it, off-screen through OSMesa");
  cmd->add_option("--plan", o->plan, "plan JSON (pchekov plan)")->required();
  cmd->add_option("--scene", o->scene, "scene MJCF file or scene name (default: the plan's scene)");
  AddArmOption(*cmd, o->arm, "the plan's arm");
  cmd->add_option("--exec", o->exec, "executions of the plan (pchekov execute) to draw as traces");
  cmd->add_option("--compare", o->compare,
                  "a second plan (e.g. deterministic Chekov) rendered beside the first");
  cmd->add_option("--compare-exec", o->compare_exec, "executions of the --compare plan");
  cmd->add_option("--out", o->out,
                  "NAME.mp4 (H.264), a folder/ or NAME_%05d.png (PNG frames); the still goes "
                  "beside it as NAME.png (default: renders/<plan name>.mp4)");
  // sizes and rates are checked by the renderer (one-line errors)
  cmd->add_option("--width", o->video.width, "frame width, 1..4096 pixels (even for MP4)")
      ->capture_default_str();
  cmd->add_option("--height", o->video.height, "frame height, 1..4096 pixels (even for MP4)")
      ->capture_default_str();
  cmd->add_option("--fps", o->video.fps, "frames per second of plan time, 1..240")
      ->capture_default_str();
  cmd->add_option("--camera", o->video.camera,
                  "a camera of the scene (e.g. workspace) or a free camera "
                  "\"lookat=x,y,z;distance=d;azimuth=a;elevation=e\"")
      ->capture_default_str();
  cmd->add_option("--hold", o->video.hold_seconds, "still frames at the end (s)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 60.0));
  cmd->add_option("--ghost-sigma", o->video.ghost_sigma,
                  "ghost offset along each principal axis of the covariance (std)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 10.0));
  cmd->add_option("--ghost-axes", o->video.ghost_axes,
                  "principal axes with ghosts (two ghosts each, at most one per joint; 0: none)")
      ->capture_default_str()
      ->check(CLI::Range(0, 1000));
  cmd->add_flag("!--linear-risk", o->video.log_risk, "risk figure on a linear scale (default log)");
  cmd->callback([&run, o] { run = [o] { return RunRender(*o); }; });
}

}  // namespace pchekov::cli
