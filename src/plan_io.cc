#include "pchekov/plan_io.h"

#include <spdlog/fmt/fmt.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "json_reader.h"
#include "pchekov/error.h"
#include "rate_json.h"

namespace pchekov {
namespace {

using nlohmann::json;

json ToJson(const Eigen::VectorXd& v) { return internal::ToStdVector(v); }

// a matrix as an array of rows
json ToJson(const Eigen::MatrixXd& m) {
  json rows = json::array();
  for (int i = 0; i < m.rows(); ++i) rows.push_back(ToJson(Eigen::VectorXd(m.row(i).transpose())));
  return rows;
}

json ToJson(const std::vector<Eigen::MatrixXd>& ms) {
  json out = json::array();
  for (const auto& m : ms) out.push_back(ToJson(m));
  return out;
}

// largest |a - b| / (1 + max |b|) over two lists of matrices; -1 for different shapes
double GainDifference(const std::vector<Eigen::MatrixXd>& a, const std::vector<Eigen::MatrixXd>& b,
                      int* where) {
  if (a.size() != b.size()) return -1;
  double worst = 0;
  for (size_t t = 0; t < a.size(); ++t) {
    if (a[t].rows() != b[t].rows() || a[t].cols() != b[t].cols()) return -1;
    if (a[t].size() == 0) continue;
    const double d = (a[t] - b[t]).cwiseAbs().maxCoeff() / (1 + b[t].cwiseAbs().maxCoeff());
    if (d > worst) {
      worst = d;
      *where = static_cast<int>(t);
    }
  }
  return worst;
}

json ToJson(const PChekovIteration& it) {
  return {{"risk", it.risk},
          {"bound", it.bound},
          {"hit_in", it.hit_in},
          {"penalties", it.penalties},
          {"total_risk", it.total_risk},
          {"screened", it.screened},
          {"planning_seconds", it.planning_seconds},
          {"risk_seconds", it.risk_seconds}};
}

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

PlanFile MakePlanFile(const Robot& robot, const PChekovResult& result,
                      const PChekovSettings& settings, const std::string& planner) {
  PlanFile plan = MakePlanFile(robot, result.plan);
  plan.planner = planner;
  plan.pchekov_status = ToString(result.status);
  plan.message = result.message;
  plan.chance = settings.chance;
  plan.risk_settings = settings.risk;
  plan.iterations = result.iterations;
  if (result.plan.status != PlanStatus::kSuccess || result.lqg.size() == 0) return plan;
  plan.noise = result.noise;
  plan.lqg = settings.lqg;
  plan.lqr_gains = result.lqg.L;
  plan.kalman_gains = result.lqg.K;
  plan.covariance = result.lqg.PositionCovariances();
  plan.risk = result.risk.waypoint;
  plan.segment_risk = result.risk.segment;
  if (settings.risk.mode == RiskMode::kDiscrete) {
    plan.bound = result.bound;
  } else {
    plan.segment_bound = result.bound;
  }
  plan.total_risk = result.risk.total;
  plan.chance_constraint_met = result.status == PChekovStatus::kSuccess;
  plan.trajectory_risk = result.trajectory_risk;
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
    if (t < static_cast<int>(plan.covariance.size())) w["covariance"] = ToJson(plan.covariance[t]);
    if (t < static_cast<int>(plan.risk.size())) w["risk"] = plan.risk[t];
    if (t < static_cast<int>(plan.bound.size())) w["bound"] = plan.bound[t];
    waypoints.push_back(std::move(w));
  }
  out["waypoints"] = std::move(waypoints);
  if (!plan.segment_risk.empty()) {
    json segments = json::array();
    for (size_t i = 0; i < plan.segment_risk.size(); ++i) {
      json g{{"from", i}, {"risk", plan.segment_risk[i]}};
      if (i < plan.segment_bound.size()) g["bound"] = plan.segment_bound[i];
      segments.push_back(std::move(g));
    }
    out["segments"] = std::move(segments);
  }
  out["chance"] = plan.chance;
  out["pchekov_status"] = plan.pchekov_status;
  const RiskSettings& rs = plan.risk_settings;
  out["risk_settings"] = {{"estimator", ToString(rs.estimator)}, {"nodes", rs.nodes},
                          {"samples", rs.samples}, {"seed", rs.seed},
                          {"mode", ToString(rs.mode)}, {"edge_resolution", rs.edge_resolution}};
  json iterations = json::array();
  for (const auto& it : plan.iterations) iterations.push_back(ToJson(it));
  out["iterations"] = std::move(iterations);
  if (!plan.covariance.empty()) {
    out["total_risk"] = plan.total_risk;
    out["chance_constraint_met"] = plan.chance_constraint_met;
    const NoiseModel& n = plan.noise;
    out["noise"] = {{"initial_position_std", ToJson(n.initial_position_std)},
                    {"initial_velocity_std", ToJson(n.initial_velocity_std)},
                    {"acceleration_psd", ToJson(n.acceleration_psd)},
                    {"camera_position_std", n.camera_position_std},
                    {"camera_orientation_std", n.camera_orientation_std},
                    {"encoder_std", n.encoder_std}};
    out["lqg"] = {{"position_weight", plan.lqg.position_weight},
                  {"velocity_weight", plan.lqg.velocity_weight},
                  {"control_weight", plan.lqg.control_weight},
                  {"final_weight", plan.lqg.final_weight}};
    // only when not the default, so that plans written before the option read the same
    if (plan.lqg.control_period > 0) out["lqg"]["control_period"] = plan.lqg.control_period;
    out["lqr_gains"] = ToJson(plan.lqr_gains);
    out["kalman_gains"] = ToJson(plan.kalman_gains);
  }
  if (plan.trajectory_risk.samples > 0) {
    out["trajectory_risk"] = internal::MotionRiskJson(plan.trajectory_risk);
  }
  return out.dump(1) + "\n";
}

namespace internal {

Json MotionRiskJson(const MotionRisk& m) {
  return {{"estimate", m.estimate},
          {"interval", {m.lower, m.upper}},
          {"confidence", m.confidence},
          {"samples", m.samples}};
}

MotionRisk MotionRiskFromJson(const JsonReader& r, const Json& object, const std::string& name,
                              const std::string& where) {
  const std::string field = where + name;
  const Json& t = r.Field(object, name, where);
  MotionRisk m;
  m.estimate = r.Number(t, "estimate", field + ".");
  const std::vector<double> interval = r.Numbers(t, "interval", field + ".");
  if (interval.size() != 2) r.Fail(field + ".interval", "must be [lower, upper]");
  m.lower = interval[0];
  m.upper = interval[1];
  m.confidence = r.Number(t, "confidence", field + ".");
  m.samples = r.Integer(t, "samples", field + ".");
  if (!(0 <= m.lower && m.lower <= m.estimate && m.estimate <= m.upper && m.upper <= 1)) {
    r.Fail(field, "needs 0 <= interval[0] <= estimate <= interval[1] <= 1");
  }
  if (m.samples < 1) r.Fail(field + ".samples", "must be >= 1");
  if (!(m.confidence > 0 && m.confidence < 1)) r.Fail(field + ".confidence", "must be in (0, 1)");
  return m;
}

}  // namespace internal

PlanFile PlanFromJson(const std::string& text, const std::string& source) {
  const json in = internal::ParseJson(text, source);
  if (!in.is_object()) throw Error(source + ": expected a JSON object (a plan)");
  const internal::JsonReader r(source);
  PlanFile plan;
  const double version = r.Number(in, "version");
  if (version != 2) {
    throw Error(source + ": unsupported plan version " + in.at("version").dump() + " (this build reads 2)");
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
    const std::string where = fmt::format("waypoints[{}].", t);
    plan.trajectory.q.push_back(r.Vector(waypoints[t], "q", dof, where));
    plan.trajectory.qd.push_back(r.Vector(waypoints[t], "qd", dof, where));
    plan.trajectory.qdd.push_back(r.Vector(waypoints[t], "qdd", dof, where));
    if (waypoints[t].contains("clearance")) {
      plan.clearance.push_back(r.Number(waypoints[t], "clearance", where));
    }
  }
  if (!plan.clearance.empty() && plan.clearance.size() != waypoints.size()) {
    throw Error(source + ": 'clearance' must be given at every waypoint or at none");
  }
  const int T = plan.trajectory.size();
  plan.chance = r.Number(in, "chance");
  plan.pchekov_status = r.String(in, "pchekov_status");
  const json& rs = r.Field(in, "risk_settings", "");
  plan.risk_settings.estimator =
      r.Choice(rs, "estimator", "risk_settings.", RiskEstimatorFromString, "gh, mc or qmc");
  plan.risk_settings.nodes = r.Integer(rs, "nodes", "risk_settings.");
  plan.risk_settings.samples = r.Integer(rs, "samples", "risk_settings.");
  plan.risk_settings.seed = r.Unsigned(rs, "seed", "risk_settings.");
  plan.risk_settings.mode =
      r.Choice(rs, "mode", "risk_settings.", RiskModeFromString, "discrete or continuous");
  plan.risk_settings.edge_resolution = r.Number(rs, "edge_resolution", "risk_settings.");
  const json& iterations = r.Field(in, "iterations", "");
  if (!iterations.is_array()) throw Error(source + ": field 'iterations' must be an array");
  for (size_t k = 0; k < iterations.size(); ++k) {
    const std::string where = fmt::format("iterations[{}].", k);
    PChekovIteration it;
    it.risk = r.Numbers(iterations[k], "risk", where);
    it.bound = r.Numbers(iterations[k], "bound", where);
    it.hit_in = r.Numbers(iterations[k], "hit_in", where);
    it.penalties = r.Integer(iterations[k], "penalties", where);
    it.total_risk = r.Number(iterations[k], "total_risk", where);
    it.planning_seconds = r.Number(iterations[k], "planning_seconds", where);
    it.risk_seconds = r.Number(iterations[k], "risk_seconds", where);
    // written before the screen existed: every iteration had the full estimate
    if (iterations[k].contains("screened")) it.screened = r.Bool(iterations[k], "screened", where);
    plan.iterations.push_back(std::move(it));
  }
  if (in.contains("trajectory_risk")) {
    plan.trajectory_risk = internal::MotionRiskFromJson(r, in, "trajectory_risk", "");
  }
  if (!in.contains("noise")) return plan;  // written without uncertainty

  // uncertainty: all or nothing
  const json& n = r.Field(in, "noise", "");
  plan.noise.initial_position_std = r.Vector(n, "initial_position_std", dof, "noise.");
  plan.noise.initial_velocity_std = r.Vector(n, "initial_velocity_std", dof, "noise.");
  plan.noise.acceleration_psd = r.Vector(n, "acceleration_psd", dof, "noise.");
  plan.noise.camera_position_std = r.Number(n, "camera_position_std", "noise.");
  plan.noise.camera_orientation_std = r.Number(n, "camera_orientation_std", "noise.");
  plan.noise.encoder_std = r.Number(n, "encoder_std", "noise.");
  try {
    plan.noise.Validate(dof);
  } catch (const Error& e) {
    throw Error(source + ": field 'noise': " + e.what());
  }
  const json& lqg = r.Field(in, "lqg", "");
  plan.lqg.position_weight = r.Number(lqg, "position_weight", "lqg.");
  plan.lqg.velocity_weight = r.Number(lqg, "velocity_weight", "lqg.");
  plan.lqg.control_weight = r.Number(lqg, "control_weight", "lqg.");
  plan.lqg.final_weight = r.Number(lqg, "final_weight", "lqg.");
  if (lqg.contains("control_period")) {
    plan.lqg.control_period = r.Number(lqg, "control_period", "lqg.");
    if (!(plan.lqg.control_period >= 0)) {
      throw Error(fmt::format("{}: field 'lqg.control_period' must be >= 0 (s), got {:g}", source,
                              plan.lqg.control_period));
    }
  }
  plan.total_risk = r.Number(in, "total_risk");
  plan.chance_constraint_met = r.Bool(in, "chance_constraint_met");
  const int m = plan.noise.observation_size(dof);
  // one gain per control step: J = (T - 1) substeps + 1
  const int J =
      std::max(T - 1, 0) * ControlSubsteps(plan.trajectory.dt, plan.lqg.control_period) + 1;
  plan.lqr_gains = r.Matrices(in, "lqr_gains", J - 1, dof, 2 * dof);
  plan.kalman_gains = r.Matrices(in, "kalman_gains", T == 0 ? 0 : J, 2 * dof, m);
  for (int t = 0; t < T; ++t) {
    const std::string where = fmt::format("waypoints[{}].", t);
    plan.covariance.push_back(r.MatrixValue(r.Field(waypoints[t], "covariance", where), dof, dof,
                                       where + "covariance"));
    plan.risk.push_back(r.Number(waypoints[t], "risk", where));
    if (waypoints[t].contains("bound")) plan.bound.push_back(r.Number(waypoints[t], "bound", where));
  }
  if (!plan.bound.empty() && static_cast<int>(plan.bound.size()) != T) {
    throw Error(source + ": 'bound' must be given at every waypoint or at none");
  }
  if (in.contains("segments")) {
    const json& segments = in["segments"];
    if (!segments.is_array() || static_cast<int>(segments.size()) != T - 1) {
      throw Error(
          fmt::format("{}: field 'segments' must be an array of {} objects", source, T - 1));
    }
    for (int i = 0; i < T - 1; ++i) {
      const std::string where = fmt::format("segments[{}].", i);
      plan.segment_risk.push_back(r.Number(segments[i], "risk", where));
      if (segments[i].contains("bound")) {
        plan.segment_bound.push_back(r.Number(segments[i], "bound", where));
      }
    }
    if (!plan.segment_bound.empty() && static_cast<int>(plan.segment_bound.size()) != T - 1) {
      throw Error(source + ": 'bound' must be given in every segment or in none");
    }
  }
  return plan;
}

void CheckPlanMatches(const PlanFile& plan, const Robot& robot, const std::string& source) {
  if (plan.arm != robot.arm() || plan.joints != robot.joint_names()) {
    throw Error(fmt::format("{}: the plan is for arm '{}' with {} joints, not the scene's '{}' arm",
                            source, plan.arm, plan.joints.size(), robot.arm()));
  }
  if (plan.model_hash != robot.model_hash()) {
    throw Error(source + ": the plan was made in another scene ('" + plan.scene + "', model " +
                plan.model_hash + "), not '" + robot.scene_path() + "' (model " +
                robot.model_hash() + "); plan again with pchekov plan in this scene (plans " +
                "saved before the model hash became FNV-1a carry an older hash too)");
  }
}

PlanController PlanExecutionController(const PlanFile& plan, const Robot& robot,
                                       const std::string& source) {
  PlanController c;
  const bool has_noise = plan.noise.acceleration_psd.size() > 0;
  c.noise = has_noise ? plan.noise : robot.noise();
  c.lqg = ComputeLqgMp(robot, plan.trajectory, c.noise, has_noise ? plan.lqg : LqgSettings{});
  if (!has_noise || plan.lqr_gains.empty()) return c;
  int at_l = 0, at_k = 0;
  const double dl = GainDifference(plan.lqr_gains, c.lqg.L, &at_l);
  const double dk = GainDifference(plan.kalman_gains, c.lqg.K, &at_k);
  if (dl < 0 || dk < 0 || dl > 1e-6 || dk > 1e-6) {
    throw Error(fmt::format(
        "{}: the plan's LQR/Kalman gains do not match LQG-MP of its trajectory and noise model "
        "(relative difference {:.3g} (L_{}) and {:.3g} (K_{}), tolerance 1e-6); re-plan with "
        "this build",
        source, dl, at_l, dk, at_k));
  }
  c.lqg.L = plan.lqr_gains;
  c.lqg.K = plan.kalman_gains;
  c.plan_gains = true;
  return c;
}

RiskPanel PanelOf(const PlanFile& plan, const ExecutionResult* execution) {
  RiskPanel panel;
  panel.planner = plan.planner;
  panel.trajectory = plan.trajectory;
  panel.covariance = plan.covariance;
  panel.risk = plan.risk;
  panel.bound = plan.bound;
  if (plan.risk_settings.mode == RiskMode::kContinuous) {
    panel.segment_risk = plan.segment_risk;
    panel.segment_bound = plan.segment_bound;
  }
  panel.total_risk = plan.total_risk;
  panel.chance = plan.chance;
  panel.execution = execution;
  return panel;
}

}  // namespace pchekov
