#include "pchekov/execution_io.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "pchekov/error.h"
#include "pchekov/io.h"
#include "pchekov/executor.h"
#include "pchekov/lqg.h"
#include "pchekov/plan_io.h"
#include "test_util.h"

namespace pchekov {
namespace {

using nlohmann::json;

ExecutionRun MakeRun(int index, bool collided) {
  ExecutionRun r;
  r.index = index;
  r.seed = RunSeed(99, index);  // above 2^53: must survive exactly
  r.collided = collided;
  if (collided) {
    r.first_collision_time = 0.734;
    r.first_collision_geoms = {"right_upper_forearm_c0", "pole"};
    r.collided_discrete = true;
    r.first_collision_waypoint = 8;
    r.colliding_waypoints = {8, 9, 11};
  }
  r.max_position_error = 0.0123456789012345;
  r.max_end_effector_error = 0.00987654321;
  r.saturated_steps = 3;
  r.end_time = 1.3;
  r.warnings = {"bad qacc (1x): the simulation went unstable, the run stopped"};
  r.end_effector_trace = {Eigen::Vector3d(0.7, -0.7, 0.19), Eigen::Vector3d(0.71, -0.69, 0.2)};
  for (int t = 0; t < 3; ++t) {
    r.waypoint_deviation.push_back(Eigen::VectorXd::LinSpaced(14, -1e-3 * t, 2e-3 + t));
    r.waypoint_estimate.push_back(Eigen::VectorXd::LinSpaced(14, 1e-4 * t, -3e-3 - t));
  }
  return r;
}

ExecutionFile MakeExecution() {
  ExecutionFile e;
  e.scene = "scenes/tabletop_pole.xml";
  e.model_hash = "0123456789abcdef";
  e.plan = "plan.json";
  e.planner = "chekov";
  e.chance = 0.1;
  e.seed = 18446744073709551557ULL;
  e.physics_timestep = 0.002;
  e.trace_dt = 0.026;
  e.dt = 0.104;
  e.stop_at_first_collision = true;
  e.contact_forces = false;
  e.gains = "plan";
  e.runs = {MakeRun(0, true), MakeRun(1, false), MakeRun(2, false)};
  e.continuous_collision_rate = ClopperPearson(1, 3);
  e.discrete_collision_rate = ClopperPearson(1, 3);
  e.satisfies_continuous = false;
  e.satisfies_discrete = false;
  e.seconds = 1.25;
  return e;
}

void ExpectSameRate(const CollisionRate& a, const CollisionRate& b) {
  EXPECT_EQ(a.collisions, b.collisions);
  EXPECT_EQ(a.runs, b.runs);
  EXPECT_EQ(a.rate, b.rate);
  EXPECT_EQ(a.lower, b.lower);
  EXPECT_EQ(a.upper, b.upper);
}

TEST(ExecutionIo, RoundTripIsExact) {
  const ExecutionFile e = MakeExecution();
  const std::string text = ExecutionToJson(e);
  const ExecutionFile back = ExecutionFromJson(text, "exec.json");
  EXPECT_EQ(back.version, 1);
  EXPECT_EQ(back.scene, e.scene);
  EXPECT_EQ(back.model_hash, e.model_hash);
  EXPECT_EQ(back.plan, e.plan);
  EXPECT_EQ(back.planner, e.planner);
  EXPECT_EQ(back.chance, e.chance);
  EXPECT_EQ(back.seed, e.seed);
  EXPECT_EQ(back.physics_timestep, e.physics_timestep);
  EXPECT_EQ(back.trace_dt, e.trace_dt);
  EXPECT_EQ(back.dt, e.dt);
  EXPECT_EQ(back.stop_at_first_collision, e.stop_at_first_collision);
  EXPECT_EQ(back.contact_forces, e.contact_forces);
  EXPECT_EQ(back.gains, e.gains);
  EXPECT_EQ(back.seconds, e.seconds);
  ExpectSameRate(back.continuous_collision_rate, e.continuous_collision_rate);
  ExpectSameRate(back.discrete_collision_rate, e.discrete_collision_rate);
  EXPECT_EQ(back.satisfies_continuous, e.satisfies_continuous);
  EXPECT_EQ(back.satisfies_discrete, e.satisfies_discrete);
  ASSERT_EQ(back.runs.size(), e.runs.size());
  for (size_t i = 0; i < e.runs.size(); ++i) {
    const ExecutionRun& a = e.runs[i];
    const ExecutionRun& b = back.runs[i];
    EXPECT_EQ(b.index, a.index);
    EXPECT_EQ(b.seed, a.seed);
    EXPECT_EQ(b.collided, a.collided);
    EXPECT_EQ(b.first_collision_time, a.first_collision_time);
    EXPECT_EQ(b.first_collision_geoms, a.first_collision_geoms);
    EXPECT_EQ(b.collided_discrete, a.collided_discrete);
    EXPECT_EQ(b.first_collision_waypoint, a.first_collision_waypoint);
    EXPECT_EQ(b.colliding_waypoints, a.colliding_waypoints);
    EXPECT_EQ(b.max_position_error, a.max_position_error);
    EXPECT_EQ(b.max_end_effector_error, a.max_end_effector_error);
    EXPECT_EQ(b.saturated_steps, a.saturated_steps);
    EXPECT_EQ(b.end_time, a.end_time);
    EXPECT_EQ(b.warnings, a.warnings);
    ASSERT_EQ(b.end_effector_trace.size(), a.end_effector_trace.size());
    for (size_t k = 0; k < a.end_effector_trace.size(); ++k) {
      EXPECT_EQ(b.end_effector_trace[k], a.end_effector_trace[k]);
    }
    ASSERT_EQ(b.waypoint_deviation.size(), a.waypoint_deviation.size());
    for (size_t t = 0; t < a.waypoint_deviation.size(); ++t) {
      EXPECT_EQ(b.waypoint_deviation[t], a.waypoint_deviation[t]);
      EXPECT_EQ(b.waypoint_estimate[t], a.waypoint_estimate[t]);
    }
  }
  // the documented layout: the rates in the summary, one line per run
  const json j = json::parse(text);
  EXPECT_EQ(j["summary"]["continuous_collision_rate"]["collisions"], 1);
  EXPECT_EQ(j["summary"]["discrete_collision_rate"]["runs"], 3);
  EXPECT_EQ(j["seed"].get<std::uint64_t>(), e.seed);
  size_t run_lines = 0;
  for (size_t at = text.find("\n  {\"index\""); at != std::string::npos;
       at = text.find("\n  {\"index\"", at + 1)) {
    ++run_lines;
  }
  EXPECT_EQ(run_lines, 3u);
}

// `mutate` applied to the JSON of MakeExecution() makes ExecutionFromJson throw a message
// that contains `needle`
void ExpectRejected(const std::function<void(json&)>& mutate, const std::string& needle) {
  json j = json::parse(ExecutionToJson(MakeExecution()));
  mutate(j);
  try {
    ExecutionFromJson(j.dump(), "bad.json");
    ADD_FAILURE() << "accepted; expected an error with '" << needle << "'";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("bad.json"), std::string::npos) << what;
    EXPECT_NE(what.find(needle), std::string::npos) << what;
  }
}

TEST(ExecutionIo, RejectsBadInput) {
  EXPECT_THROW(ExecutionFromJson("{", "bad.json"), Error);
  EXPECT_THROW(ExecutionFromJson("[1, 2]", "bad.json"), Error);
  ExpectRejected([](json& j) { j["version"] = 2; }, "unsupported execution version 2");
  ExpectRejected([](json& j) { j.erase("model_hash"); }, "missing field 'model_hash'");
  ExpectRejected([](json& j) { j["seed"] = -3; }, "'seed'");
  ExpectRejected([](json& j) { j["chance"] = 0; }, "'chance'");
  ExpectRejected([](json& j) { j["physics_timestep"] = "0.002"; },
                 "'physics_timestep' is not a number");
  ExpectRejected([](json& j) { j["dt"] = nullptr; }, "'dt' is not a number");
  ExpectRejected([](json& j) { j["summary"]["continuous_collision_rate"]["collisions"] = 4; },
                 "collisions <= runs");
  ExpectRejected([](json& j) { j["summary"]["discrete_collision_rate"]["upper"] = 0.1; },
                 "lower <= rate <= upper");
  ExpectRejected([](json& j) { j["summary"]["runs"] = 4; }, "summary counts 4");
  ExpectRejected([](json& j) { j["runs"][1]["collided"] = true; }, "runs[1].first_collision_geoms");
  ExpectRejected([](json& j) { j["runs"][0]["colliding_waypoints"] = json::array(); },
                 "runs[0].colliding_waypoints");
  ExpectRejected([](json& j) { j["runs"][2]["waypoint_deviation"][1][3] = "x"; },
                 "runs[2].waypoint_deviation[1][3]' is not a finite number");
  ExpectRejected(
      [](json& j) {
        j["runs"][2]["waypoint_estimate"][0] = json::array({1, 2});
      },
      "runs[2].waypoint_estimate[0]");
  ExpectRejected(
      [](json& j) {
        j["runs"][0]["end_effector_trace"][1] = json::array({1, 2});
      },
      "runs[0].end_effector_trace[1]");
  ExpectRejected(
      [](json& j) {
        j["runs"][1]["collided"] = true;
        j["runs"][1]["first_collision_time"] = 0.5;
        j["runs"][1]["first_collision_geoms"] = {"a", "b"};
      },
      "the summary counts 1 continuous");
}

TEST(ExecutionIo, MakeExecutionFileRecordsTheProvenanceAndThePapersVerdict) {
  const Robot pole = Robot::Load(test::SourcePath("scenes/tabletop_pole.xml"));
  ExecutionResult result;
  result.dt = 0.1;
  result.trace_dt = 0.025;
  result.physics_timestep = 0.002;
  for (int i = 0; i < 20; ++i) result.runs.push_back(MakeRun(i, i < 3));  // 3 of 20 collide
  ExecutionSettings settings;
  settings.seed = 42;
  settings.contact_forces = true;
  const ExecutionFile file =
      MakeExecutionFile(pole, result, settings, 0.1, "plan.json", "p-chekov", "plan");
  EXPECT_EQ(file.model_hash, pole.model_hash());
  EXPECT_EQ(file.scene, pole.scene_path());
  EXPECT_EQ(file.plan, "plan.json");
  EXPECT_EQ(file.planner, "p-chekov");
  EXPECT_EQ(file.gains, "plan");
  EXPECT_EQ(file.seed, 42u);
  EXPECT_TRUE(file.contact_forces);
  EXPECT_FALSE(file.stop_at_first_collision);
  EXPECT_EQ(file.runs.size(), 20u);
  EXPECT_EQ(file.dt, 0.1);
  EXPECT_EQ(file.continuous_collision_rate.collisions, 3);
  EXPECT_EQ(file.discrete_collision_rate.collisions, 3);
  EXPECT_TRUE(file.satisfies_continuous);  // 3 <= 1.5 x 0.1 x 20
  const ExecutionFile strict =
      MakeExecutionFile(pole, result, settings, 0.05, "plan.json", "p-chekov", "plan");
  EXPECT_FALSE(strict.satisfies_continuous);  // 3 > 1.5 x 0.05 x 20
}

TEST(ExecutionIo, CheckMatchesTheScene) {
  const Robot pole = Robot::Load(test::SourcePath("scenes/tabletop_pole.xml"));
  const Robot container = Robot::Load(test::SourcePath("scenes/tabletop_container.xml"));
  ExecutionFile e = MakeExecution();
  e.model_hash = pole.model_hash();
  EXPECT_NO_THROW(CheckExecutionMatches(e, pole, "exec.json"));
  try {
    CheckExecutionMatches(e, container, "exec.json");
    ADD_FAILURE() << "accepted another scene";
  } catch (const Error& err) {
    EXPECT_NE(std::string(err.what()).find("another scene"), std::string::npos) << err.what();
  }
  e.runs[1].waypoint_deviation[0].resize(12);
  EXPECT_THROW(CheckExecutionMatches(e, pole, "exec.json"), Error);
}

}  // namespace
}  // namespace pchekov

// --- the execute command ----------------------------------------------------------------------

namespace pchekov {
namespace {

using CliResult = test::CommandResult;

CliResult RunCli(const std::string& args) {
  return test::RunCommand(std::string(PCHEKOV_CLI_PATH) + " " + args);
}

// a plan file (version 2) for a short free motion in the pole scene, with LQG-MP gains
std::string PlanJson(const Robot& robot, const std::string& status, double control_period = 0) {
  Eigen::VectorXd goal = robot.HomeArm();
  goal[0] -= 0.3;
  PlanFile plan;
  plan.scene = robot.scene_path();
  plan.model_hash = robot.model_hash();
  plan.arm = robot.arm();
  plan.joints = robot.joint_names();
  plan.planner = "chekov";
  plan.status = status;
  if (status == "success") {
    plan.trajectory = TimeParameterize(Resample({robot.HomeArm(), goal}, 6), 0.1);
    plan.noise = NoiseModel::Default(robot.dof());
    plan.lqg.control_period = control_period;
    const LqgResult lqg = ComputeLqgMp(robot, plan.trajectory, plan.noise, plan.lqg);
    plan.lqr_gains = lqg.L;
    plan.kalman_gains = lqg.K;
    plan.covariance = lqg.PositionCovariances();
    plan.risk.assign(lqg.size(), 0.0);
    plan.chance = 0.2;
  }
  return PlanToJson(plan);
}

TEST(ExecuteCommand, ExecutesAPlanAndRejectsBadInputWithOneLine) {
  const Robot robot = Robot::Load(test::SourcePath("scenes/tabletop_pole.xml"));
  const test::TempFile plan(PlanJson(robot, "success"), ".json");
  const test::TempFile out("", ".json");
  const CliResult ok = RunCli("execute --plan " + plan.path() +
                              " --runs 3 --seed 5 --threads 2 --out " + out.path());
  ASSERT_EQ(ok.status, 0) << ok.err;
  EXPECT_NE(ok.out.find("continuous-time collisions: 0/3"), std::string::npos) << ok.out;
  const ExecutionFile e = ExecutionFromJson(ReadFile(out.path()), out.path());
  EXPECT_EQ(e.runs.size(), 3u);
  EXPECT_EQ(e.seed, 5u);
  EXPECT_EQ(e.chance, 0.2);  // the plan's
  EXPECT_EQ(e.gains, "plan");
  EXPECT_EQ(e.planner, "chekov");
  EXPECT_NO_THROW(CheckExecutionMatches(e, robot, out.path()));
  // not a terminal: plain progress lines
  EXPECT_NE(ok.err.find("execute: 3/3 runs"), std::string::npos) << ok.err;
  EXPECT_NE(ok.out.find("filter and controller every 0.1000 s (1 per waypoint interval)"),
            std::string::npos)
      << ok.out;

  // a plan with control steps between waypoints runs with its own gains, one per step
  const test::TempFile stepped(PlanJson(robot, "success", 0.04), ".json");
  const CliResult ok3 =
      RunCli("execute --plan " + stepped.path() + " --runs 2 --seed 5 --out " + out.path());
  ASSERT_EQ(ok3.status, 0) << ok3.err;
  EXPECT_EQ(ExecutionFromJson(ReadFile(out.path()), out.path()).gains, "plan");
  EXPECT_NE(ok3.out.find("filter and controller every 0.0333 s (3 per waypoint interval)"),
            std::string::npos)
      << ok3.out;

  const test::TempFile failed(PlanJson(robot, "no_path"), ".json");
  for (const auto& [args, needle] : std::vector<std::pair<std::string, std::string>>{
           {"--plan " + plan.path() + " --runs 0", "--runs"},
           {"--plan " + failed.path(), "no trajectory"},
           {"--plan " + plan.path() + " --scene container", "another scene"},
           {"--plan /nonexistent_plan.json", "/nonexistent_plan.json"}}) {
    const CliResult r = RunCli("execute " + args + " --out " + out.path());
    EXPECT_EQ(r.status, 1) << args;
    EXPECT_EQ(r.err.rfind("pchekov: error: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
}

}  // namespace
}  // namespace pchekov
