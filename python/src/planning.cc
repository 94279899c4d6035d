// Planning and uncertainty in Python: trajectories, the roadmap and the planners (as `pchekov
// plan` runs them), plans and their files, LQG-MP and risk estimates.
#include <spdlog/fmt/fmt.h>

#include <cstdlib>
#include <fstream>

#include "common.h"
#include "pchekov/data.h"
#include "pchekov/error.h"
#include "pchekov/io.h"
#include "pchekov/lqg.h"
#include "pchekov/pchekov.h"
#include "pchekov/plan_io.h"
#include "pchekov/planner.h"
#include "pchekov/risk.h"
#include "pchekov/roadmap.h"

namespace pchekov::python {
namespace {

// A scene's roadmap, loaded from the cache or built (and cached) as `pchekov plan` does.
struct PlannerHandle {
  CheckerPtr checker;
  RoadmapSettings settings;
  std::string cache_path;
  std::unique_ptr<Roadmap> roadmap;
};

void CheckRange(const char* name, int v, int lo, int hi) {
  if (v < lo || v > hi) {
    throw Error(fmt::format("{}: must be in [{}, {}], got {}", name, lo, hi, v));
  }
}

RiskSettings MakeRiskSettings(const std::string& estimator, int nodes, int samples,
                              std::uint64_t seed, const std::string& mode) {
  CheckRange("nodes", nodes, 1, 20);
  CheckRange("samples", samples, 0, 1000000000);
  RiskSettings s;
  s.estimator = RiskEstimatorFromString(estimator);
  s.nodes = nodes;
  s.samples = samples;
  s.seed = seed;
  s.mode = RiskModeFromString(mode);
  return s;
}

py::dict TimingsDict(const PlanTimings& t) {
  py::dict d;
  d["validation"] = t.validation;
  d["roadmap_query"] = t.roadmap_query;
  d["trajopt"] = t.trajopt;
  d["total"] = t.total;
  return d;
}

py::dict IterationDict(const PChekovIteration& it) {
  py::dict d;
  d["risk"] = ToNumpy(it.risk);
  d["bound"] = ToNumpy(it.bound);
  d["hit_in"] = ToNumpy(it.hit_in);
  d["penalties"] = it.penalties;
  d["total_risk"] = it.total_risk;
  d["screened"] = it.screened;
  d["planning_seconds"] = it.planning_seconds;
  d["risk_seconds"] = it.risk_seconds;
  return d;
}

int PlanDof(const PlanFile& p) { return static_cast<int>(p.joints.size()); }

std::shared_ptr<PlanHandle> ReadPlan(const std::string& path) {
  return std::make_shared<PlanHandle>(PlanHandle{PlanFromJson(ReadFile(path), path), path, 0});
}

py::object JsonLoads(const std::string& text) {
  return py::module_::import("json").attr("loads")(text);
}

// PChekov::Plan (or Chekov's plan and its risk) with the CLI's settings; see Planner.plan
std::shared_ptr<PlanHandle> Plan(PlannerHandle& p, py::handle start_arg, py::handle goal_arg,
                                 bool deterministic, double chance, const std::string& estimator,
                                 int nodes, int samples, std::uint64_t risk_seed,
                                 const std::string& mode, int max_iterations, double d_step,
                                 int screen_samples, double screen_factor, double initial_hit_in,
                                 int refinements, int patience, const std::string& risk_measure,
                                 const std::string& subproblem_solver, double control_period,
                                 int waypoints, int trajectory_samples,
                                 std::optional<double> time_limit, int threads) {
  const Robot& robot = p.checker->robot->robot;
  const Eigen::VectorXd start =
      start_arg.is_none() ? robot.HomeArm() : ToVector(start_arg, "start", robot.dof());
  const Eigen::VectorXd goal = ToVector(goal_arg, "goal", robot.dof());
  robot.CheckConfiguration(start, "start");
  robot.CheckConfiguration(goal, "goal");

  PChekovSettings s;
  s.chance = chance;
  s.risk = MakeRiskSettings(estimator, nodes, samples, risk_seed, mode);
  s.max_iterations = max_iterations;
  s.d_step = d_step;
  s.screen_samples = screen_samples;
  s.screen_factor = screen_factor;
  s.initial_hit_in = initial_hit_in;
  s.refinements = refinements;
  s.patience = patience;
  s.measure = RiskMeasureFromString(risk_measure);
  if (subproblem_solver != "ipopt" && subproblem_solver != "interior-point") {
    throw Error("subproblem_solver: must be 'ipopt' or 'interior-point', got '" +
                subproblem_solver + "'");
  }
  s.chekov.trajopt.ipopt_subproblems = subproblem_solver == "ipopt";
  s.lqg.control_period = control_period;
  CheckRange("waypoints", waypoints, 3, 1000);
  s.chekov.trajopt.waypoints = waypoints;
  s.trajectory_risk.samples = trajectory_samples;
  // no time limit (None): none in TrajOpt either, as --no-time-limit
  double seconds = 1e9;
  if (time_limit) {
    if (!(*time_limit > 0)) {
      throw Error(fmt::format("time_limit: must be > 0 s (None: no limit), got {:g}", *time_limit));
    }
    seconds = *time_limit;
  } else {
    s.chekov.trajopt.time_limit = 1e9;
  }
  ValidatePChekovSettings(p.checker->checker, s);
  const int nthreads = ThreadsArgument(threads);

  Busy busy(*p.checker->robot);
  const Cancellation cancel;
  const CollisionChecker& checker = p.checker->checker;
  const Roadmap& roadmap = *p.roadmap;
  auto plan = RunInterruptible(cancel, [&] {
    const auto t0 = std::chrono::steady_clock::now();
    const Context context{nthreads, Termination::After(seconds).Or(cancel)};
    PChekovResult assessed;
    if (deterministic) {
      const Chekov planner(checker, roadmap, s.chekov);
      assessed = EvaluatePlanRisk(checker, planner.Plan(start, goal, context), s, context);
    } else {
      assessed = PChekov(checker, roadmap, s).Plan(start, goal, nullptr, context);
    }
    auto handle = std::make_shared<PlanHandle>();
    handle->seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    handle->file = MakePlanFile(robot, assessed, s, deterministic ? "chekov" : "p-chekov");
    return handle;
  });
  return plan;
}

// The same p-Chekov call in C++ alone, `repeats` times: the seconds of each, for
// python/bench_overhead.py to compare the Python call against.
std::vector<double> BenchPlanCpp(PlannerHandle& p, py::handle start_arg, py::handle goal_arg,
                                 int repeats) {
  const Robot& robot = p.checker->robot->robot;
  const Eigen::VectorXd start = ToVector(start_arg, "start", robot.dof());
  const Eigen::VectorXd goal = ToVector(goal_arg, "goal", robot.dof());
  std::vector<double> seconds;
  Busy busy(*p.checker->robot);
  py::gil_scoped_release release;
  for (int i = 0; i < repeats; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const Context context{0, Termination::After(60)};  // Planner.plan's default time limit
    const PChekovResult r = PChekov(p.checker->checker, *p.roadmap).Plan(start, goal, nullptr, context);
    seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    if (r.plan.status != PlanStatus::kSuccess) throw Error("bench: " + r.plan.message);
  }
  return seconds;
}

}  // namespace

void RegisterPlanning(py::module_& m) {
  py::class_<Trajectory>(m, "Trajectory",
                         "Waypoints every dt seconds with velocities and accelerations (path.h); "
                         "q, qd, qdd are (T, dof) float64.")
      .def(py::init([](py::handle q, py::handle qd, py::handle qdd, double dt) {
             Trajectory t;
             const int dof = static_cast<int>(CheckedArray(q, "q", {-1, -1}, "(T, dof)").shape(1));
             t.q = ToRows(q, "q", dof);
             t.qd = ToRows(qd, "qd", dof);
             t.qdd = ToRows(qdd, "qdd", dof);
             t.dt = dt;
             CheckTrajectory(t, dof, "Trajectory");
             return t;
           }),
           py::arg("q"), py::arg("qd"), py::arg("qdd"), py::arg("dt"))
      .def_static("from_path",
                  [](py::handle path, double dt) {
                    const auto a = CheckedArray(path, "path", {-1, -1}, "(N, dof)");
                    const Path p = ToRows(a, "path", static_cast<int>(a.shape(1)));
                    if (p.size() < 2) throw Error("Trajectory.from_path: path needs at least 2 configurations");
                    if (!(dt > 0)) throw Error("Trajectory.from_path: dt must be > 0 s");
                    return TimeParameterize(p, dt);
                  },
                  py::arg("path"), py::arg("dt"),
                  "The clamped cubic spline through the configurations `path` (N, dof), dt "
                  "seconds apart, at rest at both ends.")
      .def_property_readonly("q", [](const Trajectory& t) { return ToNumpy(t.q, t.q.empty() ? 0 : t.q[0].size()); })
      .def_property_readonly("qd", [](const Trajectory& t) { return ToNumpy(t.qd, t.qd.empty() ? 0 : t.qd[0].size()); })
      .def_property_readonly("qdd", [](const Trajectory& t) { return ToNumpy(t.qdd, t.qdd.empty() ? 0 : t.qdd[0].size()); })
      .def_readonly("dt", &Trajectory::dt)
      .def_property_readonly("duration", &Trajectory::duration)
      .def("__len__", &Trajectory::size)
      .def("__repr__", [](const Trajectory& t) {
        return fmt::format("<pchekov.Trajectory {} waypoints, dt {:g} s>", t.size(), t.dt);
      });

  py::class_<PlanHandle, std::shared_ptr<PlanHandle>>(
      m, "Plan", "A plan as `pchekov plan` saves it (plan_io.h PlanFile): trajectory, noise, "
                 "covariances, risks, p-Chekov's iterations.")
      .def_property_readonly("planner", [](const PlanHandle& p) { return p.file.planner; })
      .def_property_readonly("status", [](const PlanHandle& p) { return p.file.status; })
      .def_property_readonly("succeeded", [](const PlanHandle& p) { return p.file.status == "success"; })
      .def_property_readonly("message", [](const PlanHandle& p) { return p.file.message; })
      .def_property_readonly("pchekov_status", [](const PlanHandle& p) { return p.file.pchekov_status; })
      .def_property_readonly("chance_constraint_met", [](const PlanHandle& p) { return p.file.chance_constraint_met; })
      .def_property_readonly("seed", [](const PlanHandle& p) { return p.file.seed; })
      .def_property_readonly("cost", [](const PlanHandle& p) { return p.file.cost; })
      .def_property_readonly("path_length", [](const PlanHandle& p) { return p.file.path_length; })
      .def_property_readonly("timings", [](const PlanHandle& p) { return TimingsDict(p.file.timings); })
      .def_property_readonly("seconds", [](const PlanHandle& p) { return p.seconds; })
      .def_property_readonly("trajectory", [](const PlanHandle& p) { return p.file.trajectory; })
      .def_property_readonly("clearance", [](const PlanHandle& p) { return ToNumpy(p.file.clearance); })
      .def_property_readonly("noise", [](const PlanHandle& p) { return p.file.noise; })
      .def_property_readonly("covariances", [](const PlanHandle& p) {
        return ToNumpy(p.file.covariance, PlanDof(p.file), PlanDof(p.file));
      })
      .def_property_readonly("lqr_gains", [](const PlanHandle& p) {
        const int dof = PlanDof(p.file);
        return ToNumpy(p.file.lqr_gains, dof, 2 * dof);
      })
      .def_property_readonly("kalman_gains", [](const PlanHandle& p) {
        const int dof = PlanDof(p.file);
        const int obs = p.file.kalman_gains.empty() ? 0 : static_cast<int>(p.file.kalman_gains[0].cols());
        return ToNumpy(p.file.kalman_gains, 2 * dof, obs);
      })
      .def_property_readonly("waypoint_risk", [](const PlanHandle& p) { return ToNumpy(p.file.risk); })
      .def_property_readonly("waypoint_bound", [](const PlanHandle& p) { return ToNumpy(p.file.bound); })
      .def_property_readonly("segment_risk", [](const PlanHandle& p) { return ToNumpy(p.file.segment_risk); })
      .def_property_readonly("segment_bound", [](const PlanHandle& p) { return ToNumpy(p.file.segment_bound); })
      .def_property_readonly("total_risk", [](const PlanHandle& p) { return p.file.total_risk; })
      .def_property_readonly(
          "trajectory_risk",
          [](const PlanHandle& p) -> py::object {
            const MotionRisk& m = p.file.trajectory_risk;
            if (m.samples == 0) return py::none();
            py::dict d;
            d["estimate"] = m.estimate;
            d["interval"] = py::make_tuple(m.lower, m.upper);
            d["confidence"] = m.confidence;
            d["samples"] = m.samples;
            return std::move(d);
          },
          "the whole motion's collision probability: dict(estimate, interval, confidence, "
          "samples), or None when not estimated (trajectory_samples=0)")
      .def_property_readonly("chance", [](const PlanHandle& p) { return p.file.chance; })
      .def_property_readonly("risk_settings", [](const PlanHandle& p) {
        const RiskSettings& r = p.file.risk_settings;
        py::dict d;
        d["estimator"] = ToString(r.estimator);
        d["nodes"] = r.nodes;
        d["samples"] = r.samples;
        d["seed"] = r.seed;
        d["mode"] = ToString(r.mode);
        d["edge_resolution"] = r.edge_resolution;
        return d;
      })
      .def_property_readonly("iterations", [](const PlanHandle& p) {
        py::list out;
        for (const PChekovIteration& it : p.file.iterations) out.append(IterationDict(it));
        return out;
      })
      .def_property_readonly("scene", [](const PlanHandle& p) { return p.file.scene; })
      .def_property_readonly("model_hash", [](const PlanHandle& p) { return p.file.model_hash; })
      .def_property_readonly("arm", [](const PlanHandle& p) { return p.file.arm; })
      .def_property_readonly("joints", [](const PlanHandle& p) { return p.file.joints; })
      .def_property_readonly("path", [](const PlanHandle& p) { return p.path; },
                             "The file it was read from or last saved to (\"\" for neither).")
      .def("to_json", [](const PlanHandle& p) { return PlanToJson(p.file); })
      .def("as_dict", [](const PlanHandle& p) { return JsonLoads(PlanToJson(p.file)); })
      .def("save",
           [](PlanHandle& p, const std::string& path) {
             WriteFileAtomic(path, PlanToJson(p.file));
             p.path = path;
           },
           py::arg("path"), "Writes the plan JSON that `pchekov plan --out` writes (atomically).")
      .def("__repr__", [](const PlanHandle& p) {
        return fmt::format("<pchekov.Plan {} {}, {} waypoints, total risk {:g}>", p.file.planner,
                           p.file.status, p.file.trajectory.size(), p.file.total_risk);
      });
  m.def("read_plan", &ReadPlan, py::arg("path"), "Reads a plan JSON (`pchekov plan --out`).");

  m.def("default_cache_dir", &DefaultCacheDir,
        "The CLI's roadmap cache folder: $PCHEKOV_CACHE_DIR, else $XDG_CACHE_HOME/pchekov, else "
        "~/.cache/pchekov.");

  const PChekovSettings d;  // the defaults of `pchekov plan`
  const RoadmapSettings r;
  py::class_<PlannerHandle, std::shared_ptr<PlannerHandle>>(
      m, "Planner",
      "Deterministic Chekov and p-Chekov on a scene's roadmap, loaded from the cache "
      "or built and cached as `pchekov plan` does.")
      .def(py::init([](py::object robot_or_checker, int roadmap_nodes, int roadmap_neighbors,
                       unsigned roadmap_seed, std::optional<std::string> cache_dir) {
             auto p = std::make_shared<PlannerHandle>();
             if (py::isinstance<CheckerHandle>(robot_or_checker)) {
               p->checker = robot_or_checker.cast<CheckerPtr>();
             } else if (py::isinstance<RobotHandle>(robot_or_checker)) {
               p->checker = std::make_shared<CheckerHandle>(robot_or_checker.cast<RobotPtr>());
             } else {
               throw py::type_error("Planner: expected a pchekov.Robot or pchekov.CollisionChecker, got " +
                                    std::string(py::str(py::type::of(robot_or_checker))));
             }
             CheckRange("roadmap_nodes", roadmap_nodes, 10, 1000000);
             p->settings.nodes = roadmap_nodes;
             p->settings.neighbors = roadmap_neighbors;
             p->settings.seed = roadmap_seed;
             const std::string dir = cache_dir ? *cache_dir : DefaultCacheDir();
             p->cache_path = Roadmap::CachePath(p->checker->checker, p->settings, dir);
             if (!std::ifstream(p->cache_path).good()) {
               py::module_::import("sys").attr("stderr").attr("write")(
                   fmt::format("building the scene's roadmap ({} milestones) on first use; it is "
                               "cached in {}\n",
                               roadmap_nodes, p->cache_path));
             }
             Busy busy(*p->checker->robot);
             py::gil_scoped_release release;
             p->roadmap = std::make_unique<Roadmap>(
                 Roadmap::LoadOrBuild(p->checker->checker, p->settings, dir));
             return p;
           }),
           py::arg("robot"), py::arg("roadmap_nodes") = r.nodes,
           py::arg("roadmap_neighbors") = r.neighbors, py::arg("roadmap_seed") = r.seed,
           py::arg("cache_dir") = py::none())
      .def_property_readonly("checker", [](const PlannerHandle& p) { return p.checker; })
      .def_property_readonly("robot", [](const PlannerHandle& p) { return p.checker->robot; })
      .def_property_readonly("cache_path", [](const PlannerHandle& p) { return p.cache_path; })
      .def_property_readonly("roadmap_size",
                             [](const PlannerHandle& p) { return p.roadmap->size(); })
      .def_property_readonly("roadmap_edges",
                             [](const PlannerHandle& p) { return p.roadmap->edge_count(); })
      .def("plan", &Plan, py::arg("start"), py::arg("goal"), py::kw_only(),
           py::arg("deterministic") = false, py::arg("chance") = d.chance,
           py::arg("estimator") = ToString(d.risk.estimator), py::arg("nodes") = d.risk.nodes,
           py::arg("samples") = d.risk.samples, py::arg("risk_seed") = d.risk.seed,
           py::arg("mode") = ToString(d.risk.mode), py::arg("max_iterations") = d.max_iterations,
           py::arg("d_step") = d.d_step, py::arg("screen_samples") = d.screen_samples,
           py::arg("screen_factor") = d.screen_factor, py::arg("initial_hit_in") = d.initial_hit_in,
           py::arg("refinements") = d.refinements, py::arg("patience") = d.patience,
           py::arg("risk_measure") = ToString(d.measure),
           py::arg("subproblem_solver") =
               d.chekov.trajopt.ipopt_subproblems ? "ipopt" : "interior-point",
           py::arg("control_period") = d.lqg.control_period,
           py::arg("waypoints") = d.chekov.trajopt.waypoints,
           py::arg("trajectory_samples") = MotionRiskSettings{}.samples,
           py::arg("time_limit") = 60.0, py::arg("threads") = 0,
           "Plans start -> goal (start None: home) with p-Chekov, or deterministic Chekov with "
           "its risk estimated, as `pchekov plan`; returns the Plan (also when no plan was "
           "found: see status). time_limit None: no limit (--no-time-limit). Releases the GIL; "
           "Ctrl-C stops it.")
      .def("_bench_plan_cpp", &BenchPlanCpp, py::arg("start"), py::arg("goal"), py::arg("repeats"))
      .def("__repr__", [](const PlannerHandle& p) {
        return fmt::format("<pchekov.Planner of '{}', roadmap of {} milestones>",
                           p.checker->robot->robot.title(), p.roadmap->size());
      });

  m.def(
      "lqg_mp",
      [](const RobotPtr& robot, py::handle trajectory, std::optional<NoiseModel> noise,
         double position_weight, double velocity_weight, double control_weight,
         double final_weight, double control_period) {
        const Trajectory t = TrajectoryArgument(trajectory, "lqg_mp", robot->robot.dof());
        LqgSettings s;
        s.position_weight = position_weight;
        s.velocity_weight = velocity_weight;
        s.control_weight = control_weight;
        s.final_weight = final_weight;
        s.control_period = control_period;
        const LqgResult lqg =
            ComputeLqgMp(robot->robot, t, noise ? *noise : robot->robot.noise(), s);
        return ToNumpy(lqg.PositionCovariances(), robot->robot.dof(), robot->robot.dof());
      },
      py::arg("robot"), py::arg("trajectory"), py::kw_only(), py::arg("noise") = py::none(),
      py::arg("position_weight") = LqgSettings{}.position_weight,
      py::arg("velocity_weight") = LqgSettings{}.velocity_weight,
      py::arg("control_weight") = LqgSettings{}.control_weight,
      py::arg("final_weight") = LqgSettings{}.final_weight,
      py::arg("control_period") = LqgSettings{}.control_period,
      "LQG-MP along a trajectory (or a Plan's) under `noise` (None: the robot's): the "
      "joint-position covariance of the true state at each waypoint, (T, dof, dof).");

  py::class_<TrajectoryRisk>(m, "TrajectoryRisk", "Estimated collision risks (risk.h).")
      .def_property_readonly("waypoint", [](const TrajectoryRisk& r) { return ToNumpy(r.waypoint); })
      .def_property_readonly("segment", [](const TrajectoryRisk& r) { return ToNumpy(r.segment); })
      .def_readonly("total", &TrajectoryRisk::total)
      .def_readonly("collision_checks", &TrajectoryRisk::collision_checks)
      .def_readonly("skipped_checks", &TrajectoryRisk::skipped_checks)
      .def_readonly("distance_queries", &TrajectoryRisk::distance_queries)
      .def_readonly("center_queries", &TrajectoryRisk::center_queries)
      .def_readonly("seconds", &TrajectoryRisk::seconds)
      .def_readonly("query_seconds", &TrajectoryRisk::query_seconds)
      .def("__repr__", [](const TrajectoryRisk& r) {
        return fmt::format("<pchekov.TrajectoryRisk total {:g}, {} waypoints>", r.total,
                           r.waypoint.size());
      });

  const RiskSettings rs;
  m.def(
      "trajectory_risk",
      [](const CheckerPtr& checker, py::handle trajectory, py::handle covariances,
         const std::string& estimator, int nodes, int samples, std::uint64_t seed,
         const std::string& mode, double edge_resolution, bool shortcut, int threads) {
        const int dof = checker->robot->robot.dof();
        const Trajectory t = TrajectoryArgument(trajectory, "trajectory_risk", dof);
        const std::vector<Eigen::MatrixXd> cov =
            ToMatrices(covariances, "covariances", t.size(), dof, dof);
        RiskSettings s = MakeRiskSettings(estimator, nodes, samples, seed, mode);
        s.edge_resolution = edge_resolution;
        s.shortcut = shortcut;
        const int nthreads = ThreadsArgument(threads);
        Busy busy(*checker->robot);
        const Cancellation cancel;
        return RunInterruptible(cancel, [&] {
          return EstimateTrajectoryRisk(checker->checker, t, cov, s,
                                        Context{nthreads, Termination().Or(cancel)});
        });
      },
      py::arg("checker"), py::arg("trajectory"), py::arg("covariances"), py::kw_only(),
      py::arg("estimator") = ToString(rs.estimator), py::arg("nodes") = rs.nodes,
      py::arg("samples") = rs.samples, py::arg("seed") = rs.seed,
      py::arg("mode") = ToString(rs.mode), py::arg("edge_resolution") = rs.edge_resolution,
      py::arg("shortcut") = rs.shortcut, py::arg("threads") = 0,
      "Collision risk of each waypoint (and segment, continuous mode) of a trajectory (or a "
      "Plan's) with joint-position covariances (T, dof, dof). Releases the GIL; Ctrl-C stops "
      "it.");
}

}  // namespace pchekov::python
