// The Table I experiment: one case at a time (plans, filter, executions) and its records.
#include "pchekov/experiment.h"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>

#include "hash.h"
#include "json_reader.h"
#include "rate_json.h"
#include "pchekov/error.h"
#include "pchekov/executor.h"
#include "pchekov/lqg.h"
#include "pchekov/path.h"
#include "pchekov/io.h"
#include "pchekov/planner.h"

namespace pchekov {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

json ToJson(const Eigen::VectorXd& v) { return internal::ToStdVector(v); }

// 64-bit FNV-1a, as hex: identifies a queries file's content in config.json

json RateJson(const CollisionRate& r) {
  return {{"collisions", r.collisions}, {"runs", r.runs}, {"rate", r.rate},
          {"lower", r.lower}, {"upper", r.upper}};
}

json OutcomeJson(const PlannerOutcome& o) {
  json j = {{"ran", o.ran},
            {"status", o.status},
            {"pchekov_status", o.pchekov_status},
            {"message", o.message},
            {"planning_seconds", o.planning_seconds},
            {"risk_seconds", o.risk_seconds},
            {"iterations", o.iterations},
            {"waypoints", o.waypoints},
            {"path_length", o.path_length},
            {"min_clearance", o.min_clearance},
            {"estimated_risk", o.estimated_risk},
            {"chance_constraint_met", o.chance_constraint_met},
            {"executed", o.executed},
            {"execution_seed", o.execution_seed},
            {"continuous", RateJson(o.continuous)},
            {"discrete", RateJson(o.discrete)},
            {"edge_only_runs", o.edge_only_runs},
            {"satisfies_continuous", o.satisfies_continuous},
            {"satisfies_discrete", o.satisfies_discrete},
            {"execution_seconds", o.execution_seconds}};
  // only where estimated, so that records made without it are unchanged
  if (o.motion_risk.samples > 0) j["motion_risk"] = internal::MotionRiskJson(o.motion_risk);
  return j;
}

PlannerOutcome OutcomeFromJson(const internal::JsonReader& r, const json& record,
                               const std::string& name) {
  const json& j = r.Field(record, name);
  const std::string w = name + ".";
  PlannerOutcome o;
  o.ran = r.Bool(j, "ran", w);
  o.status = r.String(j, "status", w);
  o.pchekov_status = r.String(j, "pchekov_status", w);
  o.message = r.String(j, "message", w);
  o.planning_seconds = r.Number(j, "planning_seconds", w);
  o.risk_seconds = r.Number(j, "risk_seconds", w);
  o.iterations = r.Integer(j, "iterations", w);
  o.waypoints = r.Integer(j, "waypoints", w);
  o.path_length = r.Number(j, "path_length", w);
  o.min_clearance = r.Number(j, "min_clearance", w);
  o.estimated_risk = r.Number(j, "estimated_risk", w);
  o.chance_constraint_met = r.Bool(j, "chance_constraint_met", w);
  o.executed = r.Bool(j, "executed", w);
  o.execution_seed = r.Unsigned(j, "execution_seed", w);
  o.continuous = internal::RateFromJson(r, j, "continuous", w, /*min_runs=*/0);
  o.discrete = internal::RateFromJson(r, j, "discrete", w, /*min_runs=*/0);
  o.edge_only_runs = r.Integer(j, "edge_only_runs", w);
  o.satisfies_continuous = r.Bool(j, "satisfies_continuous", w);
  o.satisfies_discrete = r.Bool(j, "satisfies_discrete", w);
  o.execution_seconds = r.Number(j, "execution_seconds", w);
  if (j.contains("motion_risk")) {
    o.motion_risk = internal::MotionRiskFromJson(r, j, "motion_risk", w);
  }
  return o;
}

void CheckSettings(const ExperimentSettings& s) {
  auto fail = [](const std::string& what) { throw Error("Experiment: " + what); };
  if (s.cases < 1) fail(fmt::format("cases = {} must be >= 1", s.cases));
  if (s.runs < 1) fail(fmt::format("runs = {} must be >= 1", s.runs));
  if (!(s.tolerance >= 1) || !std::isfinite(s.tolerance)) {
    fail(fmt::format("tolerance = {:g} must be a number >= 1", s.tolerance));
  }
  if (!(s.time_limit > 0)) fail(fmt::format("time_limit = {:g} s must be > 0", s.time_limit));
  if (!(s.noise_scale > 0) || !std::isfinite(s.noise_scale)) {
    fail(fmt::format("noise_scale = {:g} must be finite and > 0", s.noise_scale));
  }
  if (s.scene.empty()) fail("no scene");
  if (s.cache_dir.empty()) fail("no roadmap cache folder");
}

}  // namespace

std::string ToString(CaseStatus status) {
  switch (status) {
    case CaseStatus::kDone: return "done";
    case CaseStatus::kFiltered: return "filtered";
    case CaseStatus::kError: return "error";
  }
  return "unknown";
}

std::string CaseRecordToJson(const CaseRecord& r) {
  const json j = {{"case", r.index},
                  {"status", ToString(r.status)},
                  {"message", r.message},
                  {"start", ToJson(r.start)},
                  {"goal", ToJson(r.goal)},
                  {"near_limit", r.near_limit},
                  {"start_risk", r.start_risk},
                  {"goal_risk", r.goal_risk},
                  {"chekov", OutcomeJson(r.chekov)},
                  {"pchekov", OutcomeJson(r.pchekov)},
                  {"seconds", r.seconds}};
  return j.dump();
}

CaseRecord CaseRecordFromJson(const std::string& line, const std::string& source) {
  const json j = internal::ParseJson(line, source);
  const internal::JsonReader r(source);
  CaseRecord c;
  c.index = r.Integer(j, "case");
  const std::string status = r.String(j, "status");
  if (status == "done") c.status = CaseStatus::kDone;
  else if (status == "filtered") c.status = CaseStatus::kFiltered;
  else if (status == "error") c.status = CaseStatus::kError;
  else throw Error(source + ": unknown case status '" + status + "'");
  c.message = r.String(j, "message");
  c.start = r.Vector(j, "start");
  c.goal = r.Vector(j, "goal");
  c.near_limit = r.Bool(j, "near_limit");
  c.start_risk = r.Number(j, "start_risk");
  c.goal_risk = r.Number(j, "goal_risk");
  c.chekov = OutcomeFromJson(r, j, "chekov");
  c.pchekov = OutcomeFromJson(r, j, "pchekov");
  c.seconds = r.Number(j, "seconds");
  return c;
}

std::uint64_t CaseExecutionSeed(std::uint64_t seed, int index, int planner) {
  return RunSeed(seed, 2 * index + planner);
}

namespace {

// the roadmap, once p-Chekov's settings are known to be valid (building it can take a minute)
Roadmap ValidatedRoadmap(const CollisionChecker& checker, const ExperimentSettings& s) {
  ValidatePChekovSettings(checker, s.pchekov);
  return Roadmap::LoadOrBuild(checker, s.roadmap, s.cache_dir);
}

}  // namespace

// the scene's robot with its noise model scaled by the settings' noise_scale
Robot LoadRobot(const ExperimentSettings& s) {
  Robot robot = Robot::Load(s.scene, s.arm);
  if (s.noise_scale != 1) robot.set_noise(robot.noise().Scaled(s.noise_scale));
  return robot;
}

// with nominal_obstacles, the checker places the uncertain obstacles at home
CollisionSettings CheckerSettings(const ExperimentSettings& s) {
  CollisionSettings c;
  c.obstacle_uncertainty = !s.nominal_obstacles;
  return c;
}

struct Experiment::Impl {
  explicit Impl(const ExperimentSettings& s)
      : robot(LoadRobot(s)),
        checker(robot, CheckerSettings(s)),
        roadmap(ValidatedRoadmap(checker, s)) {}
  Robot robot;
  CollisionChecker checker;
  Roadmap roadmap;
  PaperScenario scenario = PaperScenario::kNone;
};

Experiment::Experiment(ExperimentSettings settings) : settings_(std::move(settings)) {
  CheckSettings(settings_);
  impl_ = std::make_unique<Impl>(settings_);
  impl_->scenario = PaperScenarioOf(impl_->robot);
}

Experiment::~Experiment() = default;

const Robot& Experiment::robot() const { return impl_->robot; }
PaperScenario Experiment::paper_scenario() const { return impl_->scenario; }

std::vector<Query> Experiment::MakeCases() const {
  const ExperimentSettings& s = settings_;
  if (s.queries_file.empty()) return SampleQueries(impl_->checker, s.cases, s.seed);
  std::vector<Query> all =
      QueriesFromJson(ReadFile(s.queries_file), impl_->robot, s.queries_file);
  if (static_cast<int>(all.size()) < s.cases) {
    throw Error(fmt::format("{}: holds {} queries, {} cases asked for", s.queries_file, all.size(),
                            s.cases));
  }
  all.resize(s.cases);
  return all;
}

std::string Experiment::ConfigJson() const {
  const ExperimentSettings& s = settings_;
  const PChekovSettings& p = s.pchekov;
  const TrajOptSettings& t = p.chekov.trajopt;
  const NoiseModel& noise = impl_->robot.noise();
  json cases = s.queries_file.empty()
                   ? json{{"source", "sampled"}, {"seed", s.seed}}
                   : json{{"source", s.queries_file}, {"hash", internal::Hex16(internal::Fnv1a(ReadFile(s.queries_file)))}};
  json j = {
      {"format", 1},
      {"scene", s.scene},
      {"arm", impl_->robot.arm()},
      {"model_hash", impl_->robot.model_hash()},
      {"cases", s.cases},
      {"case_source", cases},
      {"runs", s.runs},
      {"seed", s.seed},
      {"chance", p.chance},
      {"tolerance", s.tolerance},
      {"planner",
       {{"waypoints", t.waypoints},
        {"roadmap_paths", p.chekov.roadmap_paths},
        {"straight_line_seed", p.chekov.straight_line_seed},
        {"torque_fraction", t.torque_fraction},
        {"joint_limit_margin", t.joint_limit_margin},
        {"chekov_time_limit", s.time_limit},  // both planners have the same limit
        {"time_limit", s.time_limit},
        {"max_iterations", p.max_iterations},
        {"d_step", p.d_step},
        {"screen_samples", p.screen_samples},
        {"screen_factor", p.screen_factor},
        {"initial_hit_in", p.initial_hit_in},
        {"alpha", p.alpha},
        {"eta", p.eta}}},
      {"risk",
       {{"estimator", ToString(p.risk.estimator)},
        {"nodes", p.risk.nodes},
        {"samples", p.risk.samples},
        {"seed", p.risk.seed},
        {"mode", ToString(p.risk.mode)},
        {"edge_resolution", p.risk.edge_resolution},
        {"shortcut", p.risk.shortcut}}},
      {"noise",
       {{"initial_position_std", ToJson(noise.initial_position_std)},
        {"initial_velocity_std", ToJson(noise.initial_velocity_std)},
        {"acceleration_psd", ToJson(noise.acceleration_psd)},
        {"camera_position_std", noise.camera_position_std},
        {"camera_orientation_std", noise.camera_orientation_std},
        {"encoder_std", noise.encoder_std}}},
      {"lqg",
       {{"position_weight", p.lqg.position_weight},
        {"velocity_weight", p.lqg.velocity_weight},
        {"control_weight", p.lqg.control_weight},
        {"final_weight", p.lqg.final_weight}}},
      {"roadmap",
       {{"nodes", s.roadmap.nodes},
        {"neighbors", s.roadmap.neighbors},
        {"edge_resolution", s.roadmap.edge_resolution},
        {"seed", s.roadmap.seed}}}};
  // the built-in solver (the default) is recorded and Ipopt is not, so that folders made when
  // Ipopt was the default and had no key stay those of `--subproblem-solver ipopt`
  if (!t.ipopt_subproblems) j["planner"]["ipopt_subproblems"] = false;
  // the union measure (the default, and the only one before the whole-motion risk) and no
  // whole-motion estimate are not recorded, so that earlier folders stay valid
  if (p.measure == RiskMeasure::kTrajectory) j["planner"]["risk_measure"] = ToString(p.measure);
  if (p.trajectory_risk.samples > 0) {
    const MotionRiskSettings& m = p.trajectory_risk;
    j["planner"]["trajectory_risk"] = {{"estimator", ToString(m.estimator)},
                                       {"samples", m.samples},
                                       {"replicates", m.replicates},
                                       {"confidence", m.confidence},
                                       {"seed", m.seed},
                                       {"edge_resolution", m.edge_resolution},
                                       {"shortcut", m.shortcut}};
  }
  if (p.lqg.control_period > 0) j["lqg"]["control_period"] = p.lqg.control_period;
  if (s.nominal_obstacles) j["nominal_obstacles"] = true;
  if (p.refinements > 0) j["planner"]["refinements"] = p.refinements;
  // recorded when on, so that folders made before it (the paper's loop, 0) stay valid
  if (p.patience > 0) j["planner"]["patience"] = p.patience;
  return j.dump(2) + "\n";
}

namespace {

// the planner part of an outcome, from a deterministic plan's assessment or p-Chekov's result
void FillPlanned(PlannerOutcome* o, const PChekovResult& r, double planning_seconds) {
  o->ran = true;
  o->status = ToString(r.plan.status);
  o->pchekov_status = ToString(r.status);
  o->message = r.message.empty() ? r.plan.message : r.message;
  o->planning_seconds = planning_seconds;
  o->iterations = static_cast<int>(r.iterations.size());
  o->waypoints = r.plan.trajectory.size();
  if (o->waypoints > 0) o->path_length = PathLength(r.plan.trajectory.q);
  o->min_clearance = r.plan.clearance.empty()
                         ? 0
                         : *std::min_element(r.plan.clearance.begin(), r.plan.clearance.end());
  o->estimated_risk = r.risk.total;
  o->motion_risk = r.trajectory_risk;
  o->chance_constraint_met = r.status == PChekovStatus::kSuccess;
}

}  // namespace

CaseRecord Experiment::RunCase(int index, const Query& query, const Context& context) const {
  const ExperimentSettings& s = settings_;
  const auto t0 = Clock::now();
  CaseRecord r;
  r.index = index;
  r.start = query.start;
  r.goal = query.goal;
  r.near_limit = query.near_limit;
  std::string stage = "deterministic Chekov";
  try {
    const Chekov chekov(impl_->checker, impl_->roadmap, s.pchekov.chekov);
    const PlanResult plan =
        chekov.Plan(query.start, query.goal, {1, context.stop.Within(s.time_limit)});
    stage = "deterministic Chekov's risk";
    const PChekovResult assessed = EvaluatePlanRisk(impl_->checker, plan, s.pchekov, context);
    FillPlanned(&r.chekov, assessed, plan.timings.total);
    r.chekov.risk_seconds = assessed.seconds;
    if (plan.status == PlanStatus::kSuccess && !assessed.risk.waypoint.empty()) {
      r.start_risk = assessed.risk.waypoint.front();
      r.goal_risk = assessed.risk.waypoint.back();
    }
    const double limit = s.tolerance * s.pchekov.chance;
    if (r.start_risk > limit || r.goal_risk > limit) {
      r.status = CaseStatus::kFiltered;
      r.message = fmt::format("start risk {:.4f}, goal risk {:.4f}: above {:.4f}", r.start_risk,
                              r.goal_risk, limit);
      r.seconds = Since(t0);
      return r;
    }

    stage = "p-Chekov";
    // its first iteration is the deterministic plan and risk just computed (unless it starts
    // from a plan of its own, with an initial hit-in distance); its time counts
    const PChekovResult* first = s.pchekov.initial_hit_in > 0 ? nullptr : &assessed;
    const PChekovResult planned =
        PChekov(impl_->checker, impl_->roadmap, s.pchekov)
            .Plan(query.start, query.goal, first,
                  {context.threads, context.stop.Within(s.time_limit)});
    FillPlanned(&r.pchekov, planned, planned.seconds);
    for (const PChekovIteration& it : planned.iterations) r.pchekov.risk_seconds += it.risk_seconds;

    // executions of each plan that has a trajectory, with its own LQG-MP gains
    const PChekovResult* results[2] = {&assessed, &planned};
    PlannerOutcome* outcomes[2] = {&r.chekov, &r.pchekov};
    for (int k = 0; k < 2; ++k) {
      const PChekovResult& p = *results[k];
      PlannerOutcome& o = *outcomes[k];
      if (p.plan.status != PlanStatus::kSuccess || p.plan.trajectory.size() < 2) continue;
      stage = k == 0 ? "executing Chekov's plan" : "executing p-Chekov's plan";
      const auto te = Clock::now();
      const LqgResult lqg = p.lqg.size() == p.plan.trajectory.size()
                                ? p.lqg
                                : ComputeLqgMp(impl_->robot, p.plan.trajectory, p.noise,
                                               s.pchekov.lqg);
      ExecutionSettings es;
      es.runs = s.runs;
      es.seed = CaseExecutionSeed(s.seed, index, k);
      const ExecutionResult e =
          Execute(impl_->robot, p.plan.trajectory, p.noise, lqg, es, nullptr, context);
      const ExecutionVerdict verdict = Evaluate(e, s.pchekov.chance, s.tolerance);
      o.executed = true;
      o.execution_seed = es.seed;
      o.continuous = verdict.continuous;
      o.discrete = verdict.discrete;
      for (const ExecutionRun& run : e.runs) o.edge_only_runs += run.collided && !run.collided_discrete;
      o.satisfies_continuous = verdict.satisfies_continuous;
      o.satisfies_discrete = verdict.satisfies_discrete;
      o.execution_seconds = Since(te);
    }
    r.status = CaseStatus::kDone;
  } catch (const Stopped&) {
    throw;  // not the case's outcome
  } catch (const std::exception& e) {
    r.status = CaseStatus::kError;
    r.message = stage + ": " + e.what();
    spdlog::warn("experiment: case {} failed in {}", index, r.message);
  }
  r.seconds = Since(t0);
  spdlog::info("experiment: case {} {} in {:.2f} s", index, ToString(r.status), r.seconds);
  return r;
}

}  // namespace pchekov
