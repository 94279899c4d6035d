#include "pchekov/plan_io.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pchekov/error.h"

namespace pchekov {
namespace {

using nlohmann::json;

json ToJson(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }

// typed field access that names the file and the field in every error
class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  const json& Field(const json& object, const std::string& name, const std::string& where) const {
    if (!object.is_object() || !object.contains(name)) {
      throw Error(source_ + ": missing field '" + where + name + "'");
    }
    return object.at(name);
  }
  double Number(const json& object, const std::string& name, const std::string& where = "") const {
    const json& v = Field(object, name, where);
    if (!v.is_number()) throw Error(source_ + ": field '" + where + name + "' is not a number");
    const double x = v.get<double>();
    if (!std::isfinite(x)) throw Error(source_ + ": field '" + where + name + "' is not finite");
    return x;
  }
  std::string String(const json& object, const std::string& name, const std::string& where = "") const {
    const json& v = Field(object, name, where);
    if (!v.is_string()) throw Error(source_ + ": field '" + where + name + "' is not a string");
    return v.get<std::string>();
  }
  Eigen::VectorXd Vector(const json& object, const std::string& name, int size,
                         const std::string& where = "") const {
    const json& v = Field(object, name, where);
    if (!v.is_array() || static_cast<int>(v.size()) != size) {
      throw Error(source_ + ": field '" + where + name + "' must be an array of " +
                  std::to_string(size) + " numbers");
    }
    Eigen::VectorXd out(size);
    for (int i = 0; i < size; ++i) {
      if (!v[i].is_number() || !std::isfinite(v[i].get<double>())) {
        throw Error(source_ + ": field '" + where + name + "[" + std::to_string(i) +
                    "]' is not a finite number");
      }
      out[i] = v[i].get<double>();
    }
    return out;
  }

 private:
  std::string source_;
};

}  // namespace

PlanFile MakePlanFile(const Robot& robot, const PlanResult& result) {
  PlanFile plan;
  plan.scene = robot.scene_path();
  plan.model_hash = robot.model_hash();
  plan.arm = robot.arm();
  plan.joints = robot.joint_names();
  plan.planner = "chekov";
  plan.status = ToString(result.status);
  plan.message = result.message;
  plan.seed = result.seed;
  plan.cost = result.cost;
  plan.path_length = PathLength(result.trajectory.q);
  plan.timings = result.timings;
  plan.trajectory = result.trajectory;
  plan.clearance = result.clearance;
  return plan;
}

std::string PlanToJson(const PlanFile& plan) {
  json out;
  out["version"] = plan.version;
  out["scene"] = plan.scene;
  out["model_hash"] = plan.model_hash;
  out["arm"] = plan.arm;
  out["joints"] = plan.joints;
  out["planner"] = plan.planner;
  out["status"] = plan.status;
  out["message"] = plan.message;
  out["seed"] = plan.seed;
  out["cost"] = plan.cost;
  out["path_length"] = plan.path_length;
  out["timings"] = {{"validation", plan.timings.validation},
                    {"roadmap_query", plan.timings.roadmap_query},
                    {"trajopt", plan.timings.trajopt},
                    {"total", plan.timings.total}};
  out["dt"] = plan.trajectory.dt;
  out["duration"] = plan.trajectory.size() > 0 ? plan.trajectory.duration() : 0.0;
  json waypoints = json::array();
  for (int t = 0; t < plan.trajectory.size(); ++t) {
    json w;
    w["t"] = t * plan.trajectory.dt;
    w["q"] = ToJson(plan.trajectory.q[t]);
    w["qd"] = ToJson(plan.trajectory.qd[t]);
    w["qdd"] = ToJson(plan.trajectory.qdd[t]);
    if (t < static_cast<int>(plan.clearance.size())) w["clearance"] = plan.clearance[t];
    waypoints.push_back(std::move(w));
  }
  out["waypoints"] = std::move(waypoints);
  return out.dump(1) + "\n";
}

PlanFile PlanFromJson(const std::string& text, const std::string& source) {
  json in;
  try {
    in = json::parse(text);
  } catch (const json::exception& e) {
    throw Error(source + ": not valid JSON (" + e.what() + ")");
  }
  if (!in.is_object()) throw Error(source + ": expected a JSON object (a plan)");
  const Reader r(source);
  PlanFile plan;
  const double version = r.Number(in, "version");
  if (version != 1) {
    throw Error(source + ": unsupported plan version " + in["version"].dump() + " (this build reads 1)");
  }
  plan.scene = r.String(in, "scene");
  plan.model_hash = r.String(in, "model_hash");
  plan.arm = r.String(in, "arm");
  const json& joints = r.Field(in, "joints", "");
  if (!joints.is_array() || joints.empty()) throw Error(source + ": field 'joints' must be a non-empty array");
  for (const auto& j : joints) {
    if (!j.is_string()) throw Error(source + ": field 'joints' must hold strings");
    plan.joints.push_back(j.get<std::string>());
  }
  const int dof = static_cast<int>(plan.joints.size());
  plan.planner = r.String(in, "planner");
  plan.status = r.String(in, "status");
  plan.message = r.String(in, "message");
  plan.seed = r.String(in, "seed");
  plan.cost = r.Number(in, "cost");
  plan.path_length = r.Number(in, "path_length");
  const json& timings = r.Field(in, "timings", "");
  plan.timings.validation = r.Number(timings, "validation", "timings.");
  plan.timings.roadmap_query = r.Number(timings, "roadmap_query", "timings.");
  plan.timings.trajopt = r.Number(timings, "trajopt", "timings.");
  plan.timings.total = r.Number(timings, "total", "timings.");
  plan.trajectory.dt = r.Number(in, "dt");
  const json& waypoints = r.Field(in, "waypoints", "");
  if (!waypoints.is_array()) throw Error(source + ": field 'waypoints' must be an array");
  if (plan.status == "success" && (waypoints.size() < 2 || !(plan.trajectory.dt > 0))) {
    throw Error(source + ": a successful plan needs at least 2 waypoints and dt > 0");
  }
  for (size_t t = 0; t < waypoints.size(); ++t) {
    const std::string where = "waypoints[" + std::to_string(t) + "].";
    plan.trajectory.q.push_back(r.Vector(waypoints[t], "q", dof, where));
    plan.trajectory.qd.push_back(r.Vector(waypoints[t], "qd", dof, where));
    plan.trajectory.qdd.push_back(r.Vector(waypoints[t], "qdd", dof, where));
    if (waypoints[t].contains("clearance")) {
      plan.clearance.push_back(r.Number(waypoints[t], "clearance", where));
    }
  }
  return plan;
}

void CheckPlanMatches(const PlanFile& plan, const Robot& robot, const std::string& source) {
  if (plan.arm != robot.arm() || plan.joints != robot.joint_names()) {
    throw Error(source + ": the plan is for arm '" + plan.arm + "' with " +
                std::to_string(plan.joints.size()) + " joints, not the scene's '" + robot.arm() +
                "' arm");
  }
  if (plan.model_hash != robot.model_hash()) {
    throw Error(source + ": the plan was made in another scene ('" + plan.scene + "', model " +
                plan.model_hash + "), not '" + robot.scene_path() + "' (model " +
                robot.model_hash() + ")");
  }
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot read '" + path + "'");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace pchekov
