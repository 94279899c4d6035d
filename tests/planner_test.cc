#include "pchekov/planner.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <limits>

#include "pchekov/error.h"
#include "pchekov/executor.h"
#include "pchekov/lqg.h"
#include "pchekov/plan_io.h"
#include "pchekov/queries.h"
#include "planning_scene.h"
#include "test_util.h"

namespace pchekov {
namespace {

using test::Scene;
using test::SourcePath;

void ExpectValidTrajectory(const CollisionChecker& checker, const PlanResult& r,
                           const Eigen::VectorXd& start, const Eigen::VectorXd& goal) {
  const Robot& robot = checker.robot();
  ASSERT_EQ(r.status, PlanStatus::kSuccess) << r.message;
  const Trajectory& traj = r.trajectory;
  ASSERT_GE(traj.size(), 2);
  EXPECT_EQ(traj.q.front(), start);
  EXPECT_EQ(traj.q.back(), goal);
  for (int t = 0; t < traj.size(); ++t) {
    EXPECT_TRUE(((traj.q[t].array() >= robot.lower_limits().array()) &&
                 (traj.q[t].array() <= robot.upper_limits().array())).all()) << "waypoint " << t;
    EXPECT_FALSE(checker.InCollision(traj.q[t])) << "waypoint " << t;
    EXPECT_TRUE(((traj.qd[t].cwiseAbs().array() <= robot.velocity_limits().array() + 1e-9)).all())
        << "waypoint " << t;
    if (t + 1 < traj.size()) {
      EXPECT_TRUE(checker.CheckEdge(traj.q[t], traj.q[t + 1], 0.01).valid) << "edge " << t;
    }
  }
}

class ScenePlanning : public ::testing::TestWithParam<const char*> {};

TEST_P(ScenePlanning, PlansFixedQueriesSafely) {
  const test::PlanningScene& scene = Scene(GetParam());
  const CollisionChecker& checker = scene.checker;
  const Chekov planner(checker, scene.roadmap);
  const auto queries = SampleQueries(checker, 4, 2019);
  int solved = 0;
  for (const Query& q : queries) {
    const PlanResult r = planner.Plan(q.start, q.goal);
    if (r.status != PlanStatus::kSuccess) continue;
    ++solved;
    ExpectValidTrajectory(checker, r, q.start, q.goal);
    EXPECT_GT(r.timings.total, 0);
    EXPECT_GE(r.timings.total, r.timings.trajopt);
  }
  EXPECT_GE(solved, 3);
}

INSTANTIATE_TEST_SUITE_P(BothScenes, ScenePlanning,
                         ::testing::Values("scenes/tabletop_pole.xml", "scenes/tabletop_container.xml"),
                         [](const auto& info) {
                           return std::string(info.param).find("pole") != std::string::npos ? "pole" : "container";
                         });

// Baxter's left arm plans in the mirrored pole scene, where the right arm is an obstacle: the
// plan is valid, and noisy executions move only the left arm and find its contacts
TEST(LeftArm, PlansAndExecutesInTheMirroredPoleScene) {
  const test::PlanningScene& scene = Scene("scenes/tabletop_pole_left.xml");
  const Robot& robot = scene.robot;
  ASSERT_EQ(robot.arm(), "left");
  ASSERT_EQ(robot.joint_names().front(), "left_s0");
  const CollisionChecker& checker = scene.checker;
  const Chekov planner(checker, scene.roadmap);
  const auto queries = SampleQueries(checker, 3, 7);
  const Query* planned = nullptr;
  PlanResult r;
  for (const Query& q : queries) {
    // the pole stands at y = +0.35, so the two regions lie on either side of it
    EXPECT_GT(std::max(q.start_ee.y(), q.goal_ee.y()), 0.45 - 1e-9);
    EXPECT_LT(std::min(q.start_ee.y(), q.goal_ee.y()), 0.25 + 1e-9);
    if (planned) continue;
    r = planner.Plan(q.start, q.goal);
    if (r.status == PlanStatus::kSuccess) planned = &q;
  }
  ASSERT_NE(planned, nullptr) << "none of 3 queries planned";
  ExpectValidTrajectory(checker, r, planned->start, planned->goal);
  const NoiseModel noise = robot.noise().Scaled(3.0);  // enough noise for some contacts
  const LqgResult lqg = ComputeLqgMp(robot, r.trajectory, noise, LqgSettings{});
  ExecutionSettings settings;
  settings.runs = 40;
  settings.seed = 3;
  const ExecutionResult e = Execute(robot, r.trajectory, noise, lqg, settings);
  ASSERT_EQ(e.runs.size(), 40u);
  int collided = 0;
  for (const ExecutionRun& run : e.runs) {
    if (!run.collided) continue;
    ++collided;
    ASSERT_EQ(run.first_collision_geoms.size(), 2u);
    EXPECT_EQ(run.first_collision_geoms[0].rfind("left_", 0), 0u) << run.first_collision_geoms[0];
  }
  EXPECT_GT(collided, 0);  // at three times the noise, some runs touch something
  EXPECT_LT(collided, 40);
}

TEST(Chekov, InvalidStartAndGoalAreStatusesNamingTheProblem) {
  const test::PlanningScene& scene = Scene("scenes/tabletop_pole.xml");
  const Robot& robot = scene.robot;
  const CollisionChecker& checker = scene.checker;
  const Chekov planner(checker, scene.roadmap);
  const Eigen::VectorXd home = robot.HomeArm();
  // the forearm through the pole
  Eigen::VectorXd in_pole(7);
  in_pole << 0.65, 0, 0, 0, 0, 0, 0;
  PlanResult r = planner.Plan(in_pole, home);
  EXPECT_EQ(r.status, PlanStatus::kInvalidStart);
  EXPECT_NE(r.message.find("pole"), std::string::npos) << r.message;
  r = planner.Plan(home, in_pole);
  EXPECT_EQ(r.status, PlanStatus::kInvalidGoal);
  EXPECT_NE(r.message.find("in collision"), std::string::npos) << r.message;
  r = planner.Plan(home, Eigen::VectorXd::Zero(6));
  EXPECT_EQ(r.status, PlanStatus::kInvalidGoal);
  EXPECT_NE(r.message.find("expected 7 joint values, got 6"), std::string::npos) << r.message;
  Eigen::VectorXd far = home;
  far[1] = 2.0;
  r = planner.Plan(far, home);
  EXPECT_EQ(r.status, PlanStatus::kInvalidStart);
  EXPECT_NE(r.message.find("outside its limits"), std::string::npos) << r.message;
  Eigen::VectorXd nan = home;
  nan[3] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(planner.Plan(home, nan).status, PlanStatus::kInvalidGoal);
}

TEST(PlanIo, JsonRoundTripAndMismatchedScene) {
  const test::PlanningScene& scene = Scene("scenes/tabletop_pole.xml");
  const Robot& robot = scene.robot;
  const CollisionChecker& checker = scene.checker;
  const Chekov planner(checker, scene.roadmap);
  const auto q = SampleQueries(checker, 1, 5)[0];
  const PlanResult r = planner.Plan(q.start, q.goal);
  ASSERT_EQ(r.status, PlanStatus::kSuccess) << r.message;
  const PlanFile plan = MakePlanFile(robot, r);
  const PlanFile back = PlanFromJson(PlanToJson(plan), "plan.json");
  ASSERT_EQ(back.trajectory.size(), r.trajectory.size());
  for (int t = 0; t < back.trajectory.size(); ++t) {
    EXPECT_LT((back.trajectory.q[t] - r.trajectory.q[t]).norm(), 1e-15);
    EXPECT_LT((back.trajectory.qd[t] - r.trajectory.qd[t]).norm(), 1e-15);
  }
  EXPECT_EQ(back.status, "success");
  EXPECT_EQ(back.joints, robot.joint_names());
  EXPECT_NO_THROW(CheckPlanMatches(back, robot, "plan.json"));
  const Robot other = Robot::Load(SourcePath("scenes/tabletop_container.xml"));
  try {
    CheckPlanMatches(back, other, "plan.json");
    FAIL() << "a pole-scene plan matched the container scene";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("another scene"), std::string::npos) << e.what();
  }
}

TEST(PlanIo, MalformedPlansNameTheField) {
  auto message = [](const std::string& text) {
    try {
      PlanFromJson(text, "p.json");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message("{").find("p.json: not valid JSON"), std::string::npos);
  EXPECT_EQ(message("[]"), "p.json: expected a JSON object (a plan)");
  EXPECT_EQ(message(R"({"version": 7})"), "p.json: unsupported plan version 7 (this build reads 2)");
  EXPECT_EQ(message(R"({"version": 1})"), "p.json: unsupported plan version 1 (this build reads 2)");
  EXPECT_EQ(message(R"({"version": 2})"), "p.json: missing field 'scene'");
}

}  // namespace
}  // namespace pchekov
