// Execution, evaluation and validation in Python, as `pchekov execute` and `pchekov validate`
// run them.
#include <spdlog/fmt/fmt.h>

#include <mujoco/mujoco.h>

#include <mutex>

#include "common.h"
#include "pchekov/error.h"
#include "pchekov/evaluation.h"
#include "pchekov/execution_io.h"
#include "pchekov/executor.h"
#include "pchekov/io.h"
#include "pchekov/plan_io.h"
#include "pchekov/validation.h"

namespace pchekov::python {
namespace {

// MuJoCo's warnings silenced while any of these lives: the executor records them per run (as
// the CLI's execute does). Counted, so that executions on several Python threads restore the
// handler once, when the last ends.
class QuietMujocoWarnings {
 public:
  QuietMujocoWarnings() {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (depth_++ == 0) {
      previous_ = mju_user_warning;
      mju_user_warning = [](const char*) {};
    }
  }
  ~QuietMujocoWarnings() {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (--depth_ == 0) mju_user_warning = previous_;
  }
  QuietMujocoWarnings(const QuietMujocoWarnings&) = delete;
  QuietMujocoWarnings& operator=(const QuietMujocoWarnings&) = delete;

 private:
  static inline std::mutex mutex_;
  static inline int depth_ = 0;
  static inline void (*previous_)(const char*) = nullptr;
};

py::object JsonLoads(const std::string& text) {
  return py::module_::import("json").attr("loads")(text);
}

std::shared_ptr<ExecutionHandle> Execute(const RobotPtr& robot, const PlanHandle& plan, int runs,
                                         std::uint64_t seed, int threads,
                                         bool stop_at_first_collision, bool contact_forces,
                                         std::optional<double> chance_arg) {
  if (runs < 1) throw Error(fmt::format("runs: must be >= 1, got {}", runs));
  const int nthreads = ThreadsArgument(threads);
  if (chance_arg && !(*chance_arg > 0 && *chance_arg < 1)) {
    throw Error(fmt::format("chance: must be in (0, 1) (None: the plan's), got {:g}", *chance_arg));
  }
  const PlanFile& file = plan.file;
  const std::string source = plan.source();
  if (file.status != "success" || file.trajectory.size() < 2) {
    throw Error(source + ": the plan has no trajectory to execute (status '" + file.status + "'" +
                (file.message.empty() ? "" : ": " + file.message) + ")");
  }
  CheckPlanMatches(file, robot->robot, source);
  const PlanController controller = PlanExecutionController(file, robot->robot, source);
  ExecutionSettings settings;
  settings.runs = runs;
  settings.seed = seed;
  settings.stop_at_first_collision = stop_at_first_collision;
  settings.contact_forces = contact_forces;
  const double chance =
      chance_arg ? *chance_arg : (file.chance > 0 && file.chance < 1 ? file.chance : 0.1);

  Busy busy(*robot);
  const Cancellation cancel;
  const ExecutionResult result = RunInterruptible(cancel, [&] {
    const QuietMujocoWarnings quiet;
    return pchekov::Execute(robot->robot, file.trajectory, controller.noise, controller.lqg,
                            settings, nullptr, Context{nthreads, Termination().Or(cancel)});
  });
  auto out = std::make_shared<ExecutionHandle>();
  out->file = MakeExecutionFile(robot->robot, result, settings, chance, plan.path, file.planner,
                                controller.plan_gains ? "plan" : "recomputed");
  return out;
}

std::shared_ptr<ExecutionHandle> ReadExecution(const std::string& path) {
  auto out = std::make_shared<ExecutionHandle>();
  out->file = ExecutionFromJson(ReadFile(path), path);
  out->path = path;
  return out;
}

py::dict RunDict(const ExecutionRun& r, int dof2) {
  py::dict d;
  d["index"] = r.index;
  d["seed"] = r.seed;
  d["collided"] = r.collided;
  d["first_collision_time"] = r.first_collision_time;
  d["first_collision_geoms"] = r.first_collision_geoms;
  d["collided_discrete"] = r.collided_discrete;
  d["first_collision_waypoint"] = r.first_collision_waypoint;
  d["colliding_waypoints"] = r.colliding_waypoints;
  d["max_position_error"] = r.max_position_error;
  d["max_end_effector_error"] = r.max_end_effector_error;
  d["warnings"] = r.warnings;
  d["saturated_steps"] = r.saturated_steps;
  d["end_time"] = r.end_time;
  std::vector<Eigen::VectorXd> trace(r.end_effector_trace.begin(), r.end_effector_trace.end());
  d["end_effector_trace"] = ToNumpy(trace, 3);
  d["waypoint_deviation"] = ToNumpy(r.waypoint_deviation, dof2);
  d["waypoint_estimate"] = ToNumpy(r.waypoint_estimate, dof2);
  return d;
}

// 2 dof of a batch's waypoint states (0 without runs or waypoints)
int StateSize(const ExecutionFile& f) {
  for (const ExecutionRun& r : f.runs) {
    if (!r.waypoint_deviation.empty()) return static_cast<int>(r.waypoint_deviation[0].size());
  }
  return 0;
}

std::shared_ptr<ValidationReport> Validate(const RobotPtr& robot, const PlanHandle& plan,
                                           int runs, std::uint64_t seed, int threads,
                                           const py::kwargs& tolerances) {
  ValidationSettings s;
  s.runs = runs;
  s.seed = seed;
  for (auto [key, value] : tolerances) {
    const std::string k = py::str(key);
    double* field = k == "fd_step"                  ? &s.fd_step
                    : k == "probe_sigmas"           ? &s.probe_sigmas
                    : k == "dynamics_tolerance"     ? &s.dynamics_tolerance
                    : k == "jacobian_tolerance"     ? &s.jacobian_tolerance
                    : k == "nonlinearity_tolerance" ? &s.nonlinearity_tolerance
                    : k == "covariance_tolerance"   ? &s.covariance_tolerance
                    : k == "nees_tolerance"         ? &s.nees_tolerance
                    : k == "risk_tolerance"         ? &s.risk_tolerance
                                                    : nullptr;
    if (!field) {
      throw py::type_error("validate: unknown keyword '" + k + "' (ValidationSettings: fd_step, "
                           "probe_sigmas and the *_tolerance fields)");
    }
    *field = value.cast<double>();
  }
  const int nthreads = ThreadsArgument(threads);
  const PlanFile& file = plan.file;
  if (file.trajectory.size() < 2) {
    throw Error("validate: plan '" + plan.source() + "' has no trajectory (status " + file.status + ")");
  }
  CheckPlanMatches(file, robot->robot, plan.source());
  const NoiseModel noise = file.noise.acceleration_psd.size() == 0 ? robot->robot.noise() : file.noise;
  Busy busy(*robot);
  const Cancellation cancel;
  auto report = std::make_shared<ValidationReport>(RunInterruptible(cancel, [&] {
    return ValidateModels(robot->robot, file.trajectory, noise, file.lqg, file.risk, s,
                          Context{nthreads, Termination().Or(cancel)});
  }));
  report->plan = plan.path;
  return report;
}

}  // namespace

void RegisterExecution(py::module_& m) {
  py::class_<CollisionRate>(m, "CollisionRate",
                            "A collision rate with its Clopper-Pearson 95% interval.")
      .def_readonly("collisions", &CollisionRate::collisions)
      .def_readonly("runs", &CollisionRate::runs)
      .def_readonly("rate", &CollisionRate::rate)
      .def_readonly("lower", &CollisionRate::lower)
      .def_readonly("upper", &CollisionRate::upper)
      .def("__repr__", [](const CollisionRate& r) {
        return fmt::format("CollisionRate({}/{} = {:.3f}, 95% CI [{:.3f}, {:.3f}])", r.collisions,
                           r.runs, r.rate, r.lower, r.upper);
      });
  m.def("clopper_pearson", &ClopperPearson, py::arg("collisions"), py::arg("runs"),
        py::arg("confidence") = 0.95, "The exact binomial interval of collisions / runs.");

  py::class_<ExecutionHandle, std::shared_ptr<ExecutionHandle>>(
      m, "Execution", "A batch of noisy executions as `pchekov execute` saves it (execution_io.h): "
                      "rates, the paper's verdict, per-run arrays.")
      .def_property_readonly("continuous", [](const ExecutionHandle& e) { return e.file.continuous_collision_rate; })
      .def_property_readonly("discrete", [](const ExecutionHandle& e) { return e.file.discrete_collision_rate; })
      .def_property_readonly("satisfies_continuous", [](const ExecutionHandle& e) { return e.file.satisfies_continuous; })
      .def_property_readonly("satisfies_discrete", [](const ExecutionHandle& e) { return e.file.satisfies_discrete; })
      .def_property_readonly("chance", [](const ExecutionHandle& e) { return e.file.chance; })
      .def_property_readonly("seed", [](const ExecutionHandle& e) { return e.file.seed; })
      .def_property_readonly("plan", [](const ExecutionHandle& e) { return e.file.plan; })
      .def_property_readonly("planner", [](const ExecutionHandle& e) { return e.file.planner; })
      .def_property_readonly("gains", [](const ExecutionHandle& e) { return e.file.gains; })
      .def_property_readonly("scene", [](const ExecutionHandle& e) { return e.file.scene; })
      .def_property_readonly("model_hash", [](const ExecutionHandle& e) { return e.file.model_hash; })
      .def_property_readonly("physics_timestep", [](const ExecutionHandle& e) { return e.file.physics_timestep; })
      .def_property_readonly("trace_dt", [](const ExecutionHandle& e) { return e.file.trace_dt; })
      .def_property_readonly("dt", [](const ExecutionHandle& e) { return e.file.dt; })
      .def_property_readonly("seconds", [](const ExecutionHandle& e) { return e.file.seconds; })
      .def_property_readonly("stop_at_first_collision", [](const ExecutionHandle& e) { return e.file.stop_at_first_collision; })
      .def_property_readonly("contact_forces", [](const ExecutionHandle& e) { return e.file.contact_forces; })
      .def_property_readonly("path", [](const ExecutionHandle& e) { return e.path; })
      // per run, (runs,) arrays
      .def_property_readonly("collided", [](const ExecutionHandle& e) {
        return Column(e.file.runs, [](const ExecutionRun& r) { return r.collided; });
      })
      .def_property_readonly("collided_discrete", [](const ExecutionHandle& e) {
        return Column(e.file.runs, [](const ExecutionRun& r) { return r.collided_discrete; });
      })
      .def_property_readonly("first_collision_time", [](const ExecutionHandle& e) {
        return Column(e.file.runs, [](const ExecutionRun& r) { return r.first_collision_time; });
      })
      .def_property_readonly("first_collision_waypoint", [](const ExecutionHandle& e) {
        return Column(e.file.runs, [](const ExecutionRun& r) { return r.first_collision_waypoint; });
      })
      .def_property_readonly("max_position_error", [](const ExecutionHandle& e) {
        return Column(e.file.runs, [](const ExecutionRun& r) { return r.max_position_error; });
      })
      .def_property_readonly("max_end_effector_error", [](const ExecutionHandle& e) {
        return Column(e.file.runs, [](const ExecutionRun& r) { return r.max_end_effector_error; });
      })
      .def_property_readonly("saturated_steps", [](const ExecutionHandle& e) {
        return Column(e.file.runs, [](const ExecutionRun& r) { return r.saturated_steps; });
      })
      .def_property_readonly("end_time", [](const ExecutionHandle& e) {
        return Column(e.file.runs, [](const ExecutionRun& r) { return r.end_time; });
      })
      .def("run",
           [](const ExecutionHandle& e, int i) {
             if (i < 0 || i >= static_cast<int>(e.file.runs.size())) {
               throw py::index_error(
                   fmt::format("run: index {} is outside [0, {})", i, e.file.runs.size()));
             }
             return RunDict(e.file.runs[i], StateSize(e.file));
           },
           py::arg("index"),
           "Everything one run recorded, as a dict (traces and waypoint deviations as arrays).")
      .def("__len__", [](const ExecutionHandle& e) { return e.file.runs.size(); })
      .def("to_json", [](const ExecutionHandle& e) { return ExecutionToJson(e.file); })
      .def("as_dict", [](const ExecutionHandle& e) { return JsonLoads(ExecutionToJson(e.file)); })
      .def("save",
           [](ExecutionHandle& e, const std::string& path) {
             WriteFileAtomic(path, ExecutionToJson(e.file));
             e.path = path;
           },
           py::arg("path"), "Writes the execution JSON that `pchekov execute --out` writes.")
      .def("__repr__", [](const ExecutionHandle& e) {
        const CollisionRate& c = e.file.continuous_collision_rate;
        return fmt::format("<pchekov.Execution of {}: {}/{} runs collide (continuous time)>",
                           e.file.planner, c.collisions, c.runs);
      });

  const ExecutionSettings es;
  m.def("execute", &Execute, py::arg("robot"), py::arg("plan"), py::kw_only(),
        py::arg("runs") = es.runs, py::arg("seed") = es.seed, py::arg("threads") = 0,
        py::arg("stop_at_first_collision") = es.stop_at_first_collision,
        py::arg("contact_forces") = es.contact_forces, py::arg("chance") = py::none(),
        "Executes a plan `runs` times in full MuJoCo dynamics under its noise model, as "
        "`pchekov execute`; chance None: the plan's (else 0.1). Releases the GIL; Ctrl-C stops "
        "it.");
  m.def("read_execution", &ReadExecution, py::arg("path"),
        "Reads an execution JSON (`pchekov execute --out`).");

  py::class_<ValidationReport, std::shared_ptr<ValidationReport>>(
      m, "ValidationReport", "The model-validation report of a plan (validation.h).")
      .def_readonly("disagreements", &ValidationReport::disagreements)
      .def_property_readonly("ok", [](const ValidationReport& r) { return r.disagreements.empty(); })
      .def_readonly("scene", &ValidationReport::scene)
      .def_readonly("plan", &ValidationReport::plan)
      .def_readonly("waypoints", &ValidationReport::waypoints)
      .def_readonly("runs", &ValidationReport::runs)
      .def_readonly("seed", &ValidationReport::seed)
      .def_readonly("seconds", &ValidationReport::seconds)
      .def_readonly("continuous_collision_rate", &ValidationReport::continuous_collision_rate)
      .def("to_json", &ValidationToJson)
      .def("to_text", &ValidationToText)
      .def("as_dict", [](const ValidationReport& r) { return JsonLoads(ValidationToJson(r)); })
      .def("save",
           [](const ValidationReport& r, const std::string& path) {
             WriteFileAtomic(path, ValidationToJson(r));
           },
           py::arg("path"), "Writes the JSON report (`pchekov validate --json`).")
      .def("__str__", &ValidationToText)
      .def("__repr__", [](const ValidationReport& r) {
        return fmt::format("<pchekov.ValidationReport {} runs, {} disagreements>", r.runs,
                           r.disagreements.size());
      });

  const ValidationSettings vs;
  m.def("validate", &Validate, py::arg("robot"), py::arg("plan"), py::kw_only(),
        py::arg("runs") = vs.runs, py::arg("seed") = vs.seed, py::arg("threads") = 0,
        "Validates the models behind a plan's risk estimate against `runs` noisy executions, as "
        "`pchekov validate`; ValidationSettings' fd_step, probe_sigmas and *_tolerance may be "
        "given as keywords. Releases the GIL; Ctrl-C stops it.");
}

}  // namespace pchekov::python
