// The model layer in Python: scenes and robots, noise models, collision and distance queries,
// sampled queries.
#include <spdlog/fmt/fmt.h>

#include <limits>

#include "common.h"
#include "pchekov/collision.h"
#include "pchekov/data.h"
#include "pchekov/error.h"
#include "pchekov/noise.h"
#include "pchekov/queries.h"
#include "pchekov/robot.h"

namespace pchekov::python {
namespace {

int Dof(const RobotHandle& r) { return r.robot.dof(); }

RobotPtr LoadScene(const std::string& scene, const std::string& arm) {
  std::string path;
  try {
    path = FindScene(scene);
  } catch (const Error& e) {
    throw Error(std::string("scene: ") + e.what());
  }
  return std::make_shared<RobotHandle>(Robot::Load(path, arm));
}

void SetNoise(RobotHandle& r, const NoiseModel& noise) {
  if (r.busy > 0) {
    throw Error("Robot.noise: cannot change while a call on this robot runs in another thread; "
                "set it before planning or executing");
  }
  r.robot.set_noise(noise);
}

py::dict NoiseDict(const NoiseModel& n) {
  py::dict d;
  d["initial_position_std"] = ToNumpy(n.initial_position_std);
  d["initial_velocity_std"] = ToNumpy(n.initial_velocity_std);
  d["acceleration_psd"] = ToNumpy(n.acceleration_psd);
  d["camera_position_std"] = n.camera_position_std;
  d["camera_orientation_std"] = n.camera_orientation_std;
  d["encoder_std"] = n.encoder_std;
  return d;
}

// the configuration argument `name` of the checker's robot: (dof,) values, not validated
Eigen::VectorXd Q(const CheckerHandle& c, py::handle q, const char* name = "q") {
  return ToVector(q, name, c.robot->robot.dof());
}

// the closest of the proximities within query_distance, or none
py::tuple DistanceAndGradient(const CheckerHandle& c, py::handle q_arg, double query_distance) {
  const Eigen::VectorXd q = Q(c, q_arg);
  const std::vector<Proximity> near = c.checker.Proximities(q, query_distance);
  const Proximity* closest = nullptr;
  for (const Proximity& p : near) {
    if (!closest || p.distance < closest->distance) closest = &p;
  }
  if (!closest) return py::make_tuple(query_distance, ToNumpy(Eigen::VectorXd::Zero(q.size()).eval()));
  return py::make_tuple(closest->distance, ToNumpy(closest->gradient));
}

}  // namespace

void RegisterModel(py::module_& m) {
  py::class_<NoiseModel>(m, "NoiseModel",
                         "Gaussian uncertainty of an execution (noise.h): initial state, "
                         "acceleration noise density, camera and encoder noise.")
      .def(py::init([](py::handle p, py::handle v, py::handle a, double camera_position_std,
                       double camera_orientation_std, double encoder_std) {
             NoiseModel n;
             n.initial_position_std = ToVector(p, "initial_position_std", -1);
             const int dof = static_cast<int>(n.initial_position_std.size());
             n.initial_velocity_std = ToVector(v, "initial_velocity_std", dof);
             n.acceleration_psd = ToVector(a, "acceleration_psd", dof);
             n.camera_position_std = camera_position_std;
             n.camera_orientation_std = camera_orientation_std;
             n.encoder_std = encoder_std;
             n.Validate(dof, "NoiseModel");
             return n;
           }),
           py::arg("initial_position_std"), py::arg("initial_velocity_std"),
           py::arg("acceleration_psd"),
           py::arg("camera_position_std") = NoiseModel{}.camera_position_std,
           py::arg("camera_orientation_std") = NoiseModel{}.camera_orientation_std,
           py::arg("encoder_std") = NoiseModel{}.encoder_std)
      .def_static("default", &NoiseModel::Default, py::arg("dof"),
                  "The built-in values for an arm of `dof` joints (Baxter's calibration).")
      .def("scaled", &NoiseModel::Scaled, py::arg("factor"),
           "This model with every std times `factor` (the CLI's --noise-scale).")
      .def_property_readonly("dof", [](const NoiseModel& n) { return n.initial_position_std.size(); })
      .def_property_readonly("initial_position_std", [](const NoiseModel& n) { return ToNumpy(n.initial_position_std); })
      .def_property_readonly("initial_velocity_std", [](const NoiseModel& n) { return ToNumpy(n.initial_velocity_std); })
      .def_property_readonly("acceleration_psd", [](const NoiseModel& n) { return ToNumpy(n.acceleration_psd); })
      .def_readonly("camera_position_std", &NoiseModel::camera_position_std)
      .def_readonly("camera_orientation_std", &NoiseModel::camera_orientation_std)
      .def_readonly("encoder_std", &NoiseModel::encoder_std)
      .def("as_dict", &NoiseDict)
      .def("__repr__", [](const NoiseModel& n) {
        return "NoiseModel(" + std::string(py::repr(NoiseDict(n))) + ")";
      });

  py::class_<RobotHandle, RobotPtr>(m, "Robot",
                                    "A loaded scene and its planning arm (robot.h); made by "
                                    "load_scene().")
      .def_property_readonly("scene_path", [](const RobotHandle& r) { return r.robot.scene_path(); })
      .def_property_readonly("arm", [](const RobotHandle& r) { return r.robot.arm(); })
      .def_property_readonly("arms", [](const RobotHandle& r) { return r.robot.declared_arms(); })
      .def_property_readonly("title", [](const RobotHandle& r) { return r.robot.title(); })
      .def_property_readonly("model_hash", [](const RobotHandle& r) { return r.robot.model_hash(); })
      .def_property_readonly("dof", &Dof)
      .def_property_readonly("joint_names", [](const RobotHandle& r) { return r.robot.joint_names(); })
      .def_property_readonly("lower_limits", [](const RobotHandle& r) { return ToNumpy(r.robot.lower_limits()); })
      .def_property_readonly("upper_limits", [](const RobotHandle& r) { return ToNumpy(r.robot.upper_limits()); })
      .def_property_readonly("velocity_limits", [](const RobotHandle& r) { return ToNumpy(r.robot.velocity_limits()); })
      .def_property_readonly("torque_limits", [](const RobotHandle& r) { return ToNumpy(r.robot.torque_limits()); })
      .def_property_readonly("home", [](const RobotHandle& r) { return ToNumpy(r.robot.HomeArm()); })
      .def_property("noise", [](const RobotHandle& r) { return r.robot.noise(); }, &SetNoise,
                    "The noise model the planner, LQG-MP and the executor assume (a copy; assign "
                    "a NoiseModel to change it, e.g. robot.noise = robot.noise.scaled(2)).")
      .def("check_configuration",
           [](const RobotHandle& r, py::handle q, const std::string& what) {
             r.robot.CheckConfiguration(ToVector(q, what, r.robot.dof()), what);
           },
           py::arg("q"), py::arg("what") = "q",
           "Raises pchekov.Error for a non-finite value or one outside the joint limits.")
      .def("end_effector_pose",
           [](const RobotHandle& r, py::handle q) {
             DataPtr d = r.robot.MakeData();
             return ToNumpy(Eigen::MatrixXd(
                 r.robot.EndEffectorPose(d.get(), ToVector(q, "q", r.robot.dof())).matrix()));
           },
           py::arg("q"), "The end-effector site's pose in the world frame at q: (4, 4).")
      .def("end_effector_jacobian",
           [](const RobotHandle& r, py::handle q) {
             DataPtr d = r.robot.MakeData();
             return ToNumpy(Eigen::MatrixXd(
                 r.robot.EndEffectorJacobian(d.get(), ToVector(q, "q", r.robot.dof()))));
           },
           py::arg("q"), "(6, dof): linear (rows 0-2) and angular (3-5) velocity per joint.")
      .def("__repr__", [](const RobotHandle& r) {
        return fmt::format("<pchekov.Robot '{}', arm '{}', {} joints, {}>", r.robot.title(),
                           r.robot.arm(), r.robot.dof(), r.robot.scene_path());
      });

  m.def("load_scene", &LoadScene, py::arg("scene") = "pole", py::arg("arm") = "",
        "The robot of a scene: a path, or a scene name of the data folder (pole, container, "
        "iiwa_shelf, ...); `arm` names one of its declared arms (\"\": its planning arm).");
  m.def("find_scene", &FindScene, py::arg("name_or_path"), "The scene file a name finds (data.h).");
  m.def("data_dir", &DataDir, "The folder holding scenes/ and models/ (data.h).");

  py::class_<EdgeCheck>(m, "EdgeCheck", "The result of CollisionChecker.check_edge().")
      .def_readonly("valid", &EdgeCheck::valid)
      .def_readonly("first_hit", &EdgeCheck::first_hit)
      .def_readonly("states_checked", &EdgeCheck::states_checked)
      .def("__bool__", [](const EdgeCheck& e) { return e.valid; })
      .def("__repr__", [](const EdgeCheck& e) {
        return fmt::format("EdgeCheck(valid={}, first_hit={}, states_checked={})",
                           e.valid ? "True" : "False", e.first_hit, e.states_checked);
      });

  py::class_<CheckerHandle, CheckerPtr>(m, "CollisionChecker",
                                        "Collision and distance queries of a robot's planning "
                                        "arm (collision.h). Thread-safe.")
      .def(py::init([](RobotPtr robot, double max_query_distance) {
             if (!robot) throw Error("CollisionChecker: robot is None; give a pchekov.Robot");
             CollisionSettings settings;
             settings.max_query_distance = max_query_distance;
             return std::make_shared<CheckerHandle>(std::move(robot), settings);
           }),
           py::arg("robot"), py::arg("max_query_distance") = CollisionSettings{}.max_query_distance)
      .def_property_readonly("robot", [](const CheckerHandle& c) { return c.robot; })
      .def_property_readonly("max_query_distance",
                             [](const CheckerHandle& c) { return c.checker.settings().max_query_distance; })
      .def_property_readonly("pair_count", [](const CheckerHandle& c) { return c.checker.pair_count(); })
      .def_property_readonly("sweep_radii", [](const CheckerHandle& c) { return ToNumpy(c.checker.sweep_radii()); })
      .def("in_collision",
           [](const CheckerHandle& c, py::handle q) { return c.checker.InCollision(Q(c, q)); },
           py::arg("q"), "True when the arm at q touches anything it may hit (margin 0).")
      .def("colliding_pairs",
           [](const CheckerHandle& c, py::handle q) { return c.checker.CollidingPairs(Q(c, q)); },
           py::arg("q"), "The geom pairs (arm geom first) in contact at q.")
      .def("why_invalid",
           [](const CheckerHandle& c, py::handle q, const std::string& what) {
             return c.checker.WhyInvalid(Q(c, q, what.c_str()), what);
           },
           py::arg("q"), py::arg("what") = "q",
           "\"\" when q is a valid collision-free configuration, else the reason.")
      .def("signed_distance",
           [](const CheckerHandle& c, py::handle q, double query_distance) {
             return c.checker.MinDistance(Q(c, q), query_distance);
           },
           py::arg("q"), py::arg("query_distance") = CollisionSettings{}.max_query_distance,
           "Minimum signed distance (m, negative in penetration) over the arm's pairs, capped "
           "at query_distance.")
      .def("signed_distance_gradient", &DistanceAndGradient, py::arg("q"),
           py::arg("query_distance") = CollisionSettings{}.max_query_distance,
           "(distance, gradient): signed_distance(q) and d distance / d q (dof,) of the "
           "closest pair (zeros when none is within query_distance).")
      .def("proximities",
           [](const CheckerHandle& c, py::handle q, double query_distance) {
             py::list out;
             for (const Proximity& p : c.checker.Proximities(Q(c, q), query_distance)) {
               py::dict d;
               d["geom_arm"] = c.checker.GeomName(p.geom_arm);
               d["geom_other"] = c.checker.GeomName(p.geom_other);
               d["distance"] = p.distance;
               d["point_arm"] = ToNumpy(Eigen::VectorXd(p.p_WA));
               d["point_other"] = ToNumpy(Eigen::VectorXd(p.p_WB));
               d["normal"] = ToNumpy(Eigen::VectorXd(p.n_W));
               d["gradient"] = ToNumpy(p.gradient);
               out.append(d);
             }
             return out;
           },
           py::arg("q"), py::arg("query_distance") = CollisionSettings{}.max_query_distance,
           "Every arm pair closer than query_distance: a dict each (geoms, distance, nearest "
           "points, normal, gradient).")
      .def("check_edge",
           [](const CheckerHandle& c, py::handle a, py::handle b, double resolution) {
             return c.checker.CheckEdge(Q(c, a, "a"), Q(c, b, "b"), resolution);
           },
           py::arg("a"), py::arg("b"), py::arg("resolution") = 0.01,
           "Checks the straight joint-space segment a -> b at states no arm point moves more "
           "than `resolution` (m) between.")
      .def("__repr__", [](const CheckerHandle& c) {
        return fmt::format("<pchekov.CollisionChecker of '{}', {} geom pairs>",
                           c.robot->robot.title(), c.checker.pair_count());
      });

  m.def(
      "sample_queries",
      [](const CheckerPtr& checker, int count, unsigned seed, double near_limit_share,
         double limit_clearance, int ik_seeds, int max_poses) {
        if (count < 1) throw Error(fmt::format("count: must be >= 1, got {}", count));
        QuerySettings s;
        s.near_limit_share = near_limit_share;
        s.limit_clearance = limit_clearance;
        s.ik_seeds = ik_seeds;
        s.max_poses = max_poses;
        std::vector<Query> queries;
        {
          Busy busy(*checker->robot);
          py::gil_scoped_release release;
          queries = SampleQueries(checker->checker, count, seed, s);
        }
        py::list out;
        for (const Query& q : queries) out.append(py::make_tuple(ToNumpy(q.start), ToNumpy(q.goal)));
        return out;
      },
      py::arg("checker"), py::arg("count") = 10, py::arg("seed") = 1,
      py::arg("near_limit_share") = QuerySettings{}.near_limit_share,
      py::arg("limit_clearance") = QuerySettings{}.limit_clearance,
      py::arg("ik_seeds") = QuerySettings{}.ik_seeds,
      py::arg("max_poses") = QuerySettings{}.max_poses,
      "`count` (start, goal) pairs drawn with `seed` in the scene's query regions, as "
      "`pchekov queries`.");
}

}  // namespace pchekov::python
