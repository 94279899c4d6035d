// Risk videos and stills in Python, as `pchekov render` makes them (OSMesa, on the CPU).
#include <sys/stat.h>

#include "common.h"
#include "pchekov/collision.h"
#include "pchekov/data.h"
#include "pchekov/error.h"
#include "pchekov/plan_io.h"
#include "pchekov/render.h"

namespace pchekov::python {
namespace {

std::string Stem(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
  const size_t dot = name.find_last_of('.');
  return dot == std::string::npos || dot == 0 ? name : name.substr(0, dot);
}

// a still alone: a .png path that is not a frame pattern
bool IsStill(const std::string& out) {
  return out.size() > 4 && out.compare(out.size() - 4, 4, ".png") == 0 &&
         out.find('%') == std::string::npos;
}

RenderOutput Output(const std::string& out) {
  try {
    return RenderOutput::FromPath(out);
  } catch (const Error& e) {  // the CLI's message names --out
    const std::string m = e.what();
    throw Error(m.rfind("--out: ", 0) == 0 ? "out: " + m.substr(7) : m);
  }
}

py::dict Render(const PlanHandle& plan, const std::shared_ptr<ExecutionHandle>& execution,
                std::optional<std::string> out_arg, const std::shared_ptr<PlanHandle>& compare,
                const std::shared_ptr<ExecutionHandle>& compare_execution, RobotPtr robot,
                int width, int height, double fps, const std::string& camera, double hold,
                double ghost_sigma, int ghost_axes, bool log_risk) {
  if (!robot) {  // the plan's scene, as the CLI without --scene
    robot = std::make_shared<RobotHandle>(Robot::Load(FindScene(plan.file.scene), plan.file.arm));
  }
  std::string out = out_arg ? *out_arg : "";
  if (out.empty()) {
    ::mkdir("renders", 0755);  // the default folder, made when missing
    out = "renders/" + (plan.path.empty() ? std::string("plan") : Stem(plan.path)) + ".mp4";
  }
  const bool still = IsStill(out);
  RenderOutput output;
  if (!still) output = Output(out);

  CheckPlanMatches(plan.file, robot->robot, plan.source());
  if (execution) CheckExecutionMatches(execution->file, robot->robot, "execution");
  if (compare) CheckPlanMatches(compare->file, robot->robot, compare->source());
  if (compare_execution) {
    if (!compare) throw Error("compare_execution: needs compare");
    CheckExecutionMatches(compare_execution->file, robot->robot, "compare_execution");
  }
  RiskVideoSettings s;
  s.width = width;
  s.height = height;
  s.fps = fps;
  s.camera = camera;
  s.hold_seconds = hold;
  s.ghost_sigma = ghost_sigma;
  s.ghost_axes = ghost_axes;
  s.log_risk = log_risk;

  Busy busy(*robot);
  const Cancellation cancel;
  const int frames = RunInterruptible(cancel, [&] {
    // the OSMesa context belongs to this thread: the renderer is made and used here
    const CollisionChecker checker(robot->robot);
    std::vector<RiskPanel> panels = {PanelOf(plan.file, execution ? &execution->file : nullptr)};
    if (compare) {
      panels.push_back(PanelOf(compare->file, compare_execution ? &compare_execution->file : nullptr));
    }
    RiskRenderer renderer(checker, panels, s);
    if (still) {
      WritePng(renderer.Summary(), out);
      return 0;
    }
    WriteRiskVideo(renderer, output, [&](int, int) {
      if (cancel.requested()) throw Stopped("render: cancelled");
    });
    return renderer.frame_count();
  });
  py::dict result;
  result["video"] = still ? py::object(py::none()) : py::cast(output.video);
  result["summary"] = still ? out : output.summary;
  result["frames"] = frames;
  return result;
}

}  // namespace

void RegisterRender(py::module_& m) {
  const RiskVideoSettings d;
  m.def("render", &Render, py::arg("plan"), py::arg("execution") = nullptr,
        py::arg("out") = py::none(), py::kw_only(), py::arg("compare") = nullptr,
        py::arg("compare_execution") = nullptr, py::arg("robot") = nullptr,
        py::arg("width") = d.width, py::arg("height") = d.height, py::arg("fps") = d.fps,
        py::arg("camera") = d.camera, py::arg("hold") = d.hold_seconds,
        py::arg("ghost_sigma") = d.ghost_sigma, py::arg("ghost_axes") = d.ghost_axes,
        py::arg("log_risk") = d.log_risk,
        "The risk video of a plan (with its executions' traces, and a second plan beside it) "
        "and its still, as `pchekov render`: out is NAME.mp4, a folder/ or NAME_%05d.png (the "
        "still goes beside it as NAME.png), or NAME.png for the still alone (default: "
        "renders/<plan file name>.mp4). Returns {'video', 'summary', 'frames'}. Releases the "
        "GIL; Ctrl-C stops it.");
}

}  // namespace pchekov::python
