#include "pchekov/execution_io.h"

#include <spdlog/fmt/fmt.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "json_reader.h"
#include "rate_json.h"
#include "pchekov/error.h"

namespace pchekov {
namespace {

using Json = nlohmann::ordered_json;

Json ToJson(const Eigen::VectorXd& v) { return internal::ToStdVector(v); }

Json ToJson(const CollisionRate& r) {
  return {{"collisions", r.collisions},
          {"runs", r.runs},
          {"rate", r.rate},
          {"lower", r.lower},
          {"upper", r.upper}};
}

Json ToJson(const ExecutionRun& r) {
  Json out;
  out["index"] = r.index;
  out["seed"] = r.seed;
  out["collided"] = r.collided;
  out["first_collision_time"] = r.first_collision_time;
  out["first_collision_geoms"] = r.first_collision_geoms;
  out["collided_discrete"] = r.collided_discrete;
  out["first_collision_waypoint"] = r.first_collision_waypoint;
  out["colliding_waypoints"] = r.colliding_waypoints;
  out["max_position_error"] = r.max_position_error;
  out["max_end_effector_error"] = r.max_end_effector_error;
  out["saturated_steps"] = r.saturated_steps;
  out["end_time"] = r.end_time;
  out["warnings"] = r.warnings;
  Json trace = Json::array();
  for (const auto& p : r.end_effector_trace) trace.push_back({p.x(), p.y(), p.z()});
  out["end_effector_trace"] = std::move(trace);
  Json deviation = Json::array();
  for (const auto& x : r.waypoint_deviation) deviation.push_back(ToJson(x));
  out["waypoint_deviation"] = std::move(deviation);
  Json estimate = Json::array();
  for (const auto& x : r.waypoint_estimate) estimate.push_back(ToJson(x));
  out["waypoint_estimate"] = std::move(estimate);
  return out;
}


ExecutionRun RunFromJson(const internal::JsonReader& r, const internal::Json& in,
                         const std::string& where) {
  ExecutionRun run;
  run.index = r.Integer(in, "index", where);
  run.seed = r.Unsigned(in, "seed", where);
  run.collided = r.Bool(in, "collided", where);
  run.first_collision_time = r.Number(in, "first_collision_time", where);
  run.first_collision_geoms = r.Strings(in, "first_collision_geoms", where);
  if (run.collided != (run.first_collision_geoms.size() == 2) ||
      run.collided != (run.first_collision_time >= 0)) {
    r.Fail(where + "first_collision_geoms",
           "must name two geoms, with first_collision_time >= 0, exactly when 'collided' is true");
  }
  run.collided_discrete = r.Bool(in, "collided_discrete", where);
  run.first_collision_waypoint = r.Integer(in, "first_collision_waypoint", where);
  for (const internal::Json& t : r.Array(in, "colliding_waypoints", where)) {
    // read as int64 first: a huge index would wrap in int (one above int64's range reads < 0)
    if (!t.is_number_integer() || t.get<std::int64_t>() < 0 ||
        t.get<std::int64_t>() > std::numeric_limits<int>::max()) {
      r.Fail(where + "colliding_waypoints",
             "must hold waypoint indices (integers from 0 to 2147483647)");
    }
    run.colliding_waypoints.push_back(t.get<int>());
  }
  if (run.collided_discrete == run.colliding_waypoints.empty() ||
      (run.collided_discrete && run.first_collision_waypoint != run.colliding_waypoints.front())) {
    r.Fail(where + "colliding_waypoints",
           "must be non-empty, starting at first_collision_waypoint, exactly when "
           "'collided_discrete' is true");
  }
  run.max_position_error = r.Number(in, "max_position_error", where);
  run.max_end_effector_error = r.Number(in, "max_end_effector_error", where);
  run.saturated_steps = r.Integer(in, "saturated_steps", where);
  run.end_time = r.Number(in, "end_time", where);
  run.warnings = r.Strings(in, "warnings", where);
  const internal::Json& trace = r.Array(in, "end_effector_trace", where);
  for (size_t i = 0; i < trace.size(); ++i) {
    run.end_effector_trace.push_back(
        r.VectorValue(trace[i], 3, fmt::format("{}end_effector_trace[{}]", where, i)));
  }
  const internal::Json& deviation = r.Array(in, "waypoint_deviation", where);
  const internal::Json& estimate = r.Array(in, "waypoint_estimate", where);
  if (deviation.size() != estimate.size()) {
    r.Fail(where + "waypoint_estimate", "must have as many entries as waypoint_deviation");
  }
  for (size_t t = 0; t < deviation.size(); ++t) {
    const std::string i = fmt::format("[{}]", t);
    run.waypoint_deviation.push_back(r.VectorValue(deviation[t], -1, where + "waypoint_deviation" + i));
    const int n = static_cast<int>(run.waypoint_deviation.back().size());
    if (n == 0 || n % 2 != 0 || (t > 0 && n != run.waypoint_deviation.front().size())) {
      r.Fail(where + "waypoint_deviation" + i, "must hold 2 dof numbers at every waypoint");
    }
    run.waypoint_estimate.push_back(r.VectorValue(estimate[t], n, where + "waypoint_estimate" + i));
  }
  return run;
}

}  // namespace

namespace internal {

CollisionRate RateFromJson(const JsonReader& r, const Json& object, const std::string& name,
                           const std::string& where, int min_runs) {
  const Json& v = r.Field(object, name, where);
  const std::string w = where + name + ".";
  CollisionRate rate;
  rate.collisions = r.Integer(v, "collisions", w);
  rate.runs = r.Integer(v, "runs", w);
  rate.rate = r.Number(v, "rate", w);
  rate.lower = r.Number(v, "lower", w);
  rate.upper = r.Number(v, "upper", w);
  if (rate.runs < min_runs || rate.collisions < 0 || rate.collisions > rate.runs) {
    r.Fail(where + name, fmt::format("needs 0 <= collisions <= runs and runs >= {}", min_runs));
  }
  if (!(0 <= rate.lower && rate.lower <= rate.rate && rate.rate <= rate.upper && rate.upper <= 1)) {
    r.Fail(where + name, "needs 0 <= lower <= rate <= upper <= 1");
  }
  return rate;
}

}  // namespace internal

std::string ExecutionToJson(const ExecutionFile& e) {
  Json out;
  out["version"] = e.version;
  out["scene"] = e.scene;
  out["model_hash"] = e.model_hash;
  out["plan"] = e.plan;
  out["planner"] = e.planner;
  out["chance"] = e.chance;
  out["seed"] = e.seed;
  out["physics_timestep"] = e.physics_timestep;
  out["trace_dt"] = e.trace_dt;
  out["dt"] = e.dt;
  out["stop_at_first_collision"] = e.stop_at_first_collision;
  out["contact_forces"] = e.contact_forces;
  out["gains"] = e.gains;
  out["seconds"] = e.seconds;
  out["summary"] = {{"runs", static_cast<int>(e.runs.size())},
                    {"continuous_collision_rate", ToJson(e.continuous_collision_rate)},
                    {"discrete_collision_rate", ToJson(e.discrete_collision_rate)},
                    {"satisfies_continuous", e.satisfies_continuous},
                    {"satisfies_discrete", e.satisfies_discrete}};
  // one line per top-level field and per run, so the file stays readable and diffable
  std::string text = "{\n";
  bool first = true;
  for (const auto& [key, value] : out.items()) {
    text += (first ? " " : ",\n ") + Json(key).dump() + ": " + value.dump();
    first = false;
  }
  text += ",\n \"runs\": [";
  for (size_t i = 0; i < e.runs.size(); ++i) {
    text += (i ? ",\n  " : "\n  ") + ToJson(e.runs[i]).dump();
  }
  text += e.runs.empty() ? "]\n}\n" : "\n ]\n}\n";
  return text;
}

ExecutionFile ExecutionFromJson(const std::string& text, const std::string& source) {
  const internal::Json in = internal::ParseJson(text, source);
  if (!in.is_object()) throw Error(source + ": expected a JSON object (an execution)");
  const internal::JsonReader r(source);
  ExecutionFile e;
  const double version = r.Number(in, "version");
  if (version != 1) {
    throw Error(source + ": unsupported execution version " + in.at("version").dump() +
                " (this build reads 1)");
  }
  e.scene = r.String(in, "scene");
  e.model_hash = r.String(in, "model_hash");
  e.plan = r.String(in, "plan");
  e.planner = r.String(in, "planner");
  e.chance = r.Number(in, "chance");
  if (!(e.chance > 0 && e.chance < 1)) r.Fail("chance", "must be in (0, 1)");
  e.seed = r.Unsigned(in, "seed");
  e.physics_timestep = r.Number(in, "physics_timestep");
  e.trace_dt = r.Number(in, "trace_dt");
  e.dt = r.Number(in, "dt");
  if (!(e.physics_timestep > 0)) r.Fail("physics_timestep", "must be > 0");
  if (!(e.trace_dt > 0)) r.Fail("trace_dt", "must be > 0");
  if (!(e.dt > 0)) r.Fail("dt", "must be > 0");
  e.stop_at_first_collision = r.Bool(in, "stop_at_first_collision");
  e.contact_forces = r.Bool(in, "contact_forces");
  e.gains = r.String(in, "gains");
  e.seconds = r.Number(in, "seconds");
  const internal::Json& summary = r.Field(in, "summary", "");
  const int runs = r.Integer(summary, "runs", "summary.");
  e.continuous_collision_rate = internal::RateFromJson(r, summary, "continuous_collision_rate", "summary.");
  e.discrete_collision_rate = internal::RateFromJson(r, summary, "discrete_collision_rate", "summary.");
  e.satisfies_continuous = r.Bool(summary, "satisfies_continuous", "summary.");
  e.satisfies_discrete = r.Bool(summary, "satisfies_discrete", "summary.");
  const internal::Json& list = r.Array(in, "runs", "");
  if (static_cast<int>(list.size()) != runs || e.continuous_collision_rate.runs != runs ||
      e.discrete_collision_rate.runs != runs) {
    throw Error(fmt::format("{}: 'runs' holds {} runs but the summary counts {}", source,
                            list.size(), runs));
  }
  int continuous = 0, discrete = 0;
  for (size_t i = 0; i < list.size(); ++i) {
    e.runs.push_back(RunFromJson(r, list[i], fmt::format("runs[{}].", i)));
    continuous += e.runs.back().collided;
    discrete += e.runs.back().collided_discrete;
  }
  if (continuous != e.continuous_collision_rate.collisions ||
      discrete != e.discrete_collision_rate.collisions) {
    throw Error(fmt::format(
        "{}: the summary counts {} continuous and {} discrete collisions but the runs hold {} and "
        "{}",
        source, e.continuous_collision_rate.collisions, e.discrete_collision_rate.collisions,
        continuous, discrete));
  }
  return e;
}

ExecutionFile MakeExecutionFile(const Robot& robot, const ExecutionResult& result,
                                const ExecutionSettings& settings, double chance,
                                const std::string& plan, const std::string& planner,
                                const std::string& gains) {
  ExecutionFile file;
  static_cast<ExecutionResult&>(file) = result;
  file.scene = robot.scene_path();
  file.model_hash = robot.model_hash();
  file.plan = plan;
  file.planner = planner;
  file.chance = chance;
  file.seed = settings.seed;
  file.stop_at_first_collision = settings.stop_at_first_collision;
  file.contact_forces = settings.contact_forces;
  file.gains = gains;
  const ExecutionVerdict verdict = Evaluate(result, chance);
  file.continuous_collision_rate = verdict.continuous;
  file.discrete_collision_rate = verdict.discrete;
  file.satisfies_continuous = verdict.satisfies_continuous;
  file.satisfies_discrete = verdict.satisfies_discrete;
  return file;
}

void CheckExecutionMatches(const ExecutionFile& execution, const Robot& robot,
                           const std::string& source) {
  if (execution.model_hash != robot.model_hash()) {
    throw Error(source + ": the execution was made in another scene ('" + execution.scene +
                "', model " + execution.model_hash + "), not '" + robot.scene_path() + "' (model " +
                robot.model_hash() + "); execute its plan again with pchekov execute (files " +
                "saved before the model hash became FNV-1a carry an older hash too)");
  }
  for (size_t i = 0; i < execution.runs.size(); ++i) {
    const auto& dev = execution.runs[i].waypoint_deviation;
    if (!dev.empty() && dev.front().size() != 2 * robot.dof()) {
      throw Error(fmt::format(
          "{}: run {} has {} state components per waypoint, not {} (2 x the scene's arm joints)",
          source, i, dev.front().size(), 2 * robot.dof()));
    }
  }
}

}  // namespace pchekov
