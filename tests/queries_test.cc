#include "pchekov/queries.h"

#include <gtest/gtest.h>

#include <random>

#include "pchekov/error.h"
#include "pchekov/ik.h"
#include "test_util.h"

namespace pchekov {
namespace {

using test::SourcePath;

TEST(Ik, RecoversPosesOfRandomConfigurations) {
  const Robot robot = Robot::Load(SourcePath("scenes/tabletop_pole.xml"));
  DataPtr d = robot.MakeData();
  std::mt19937_64 rng(4);
  int solved = 0;
  for (int k = 0; k < 20; ++k) {
    Eigen::VectorXd q(7), seed(7);
    for (int i = 0; i < 7; ++i) {
      const double lo = robot.lower_limits()[i] + 0.2, hi = robot.upper_limits()[i] - 0.2;
      q[i] = std::uniform_real_distribution<double>(lo, hi)(rng);
      seed[i] = std::clamp(q[i] + std::uniform_real_distribution<double>(-0.3, 0.3)(rng), lo, hi);
    }
    const Eigen::Isometry3d target = robot.EndEffectorPose(d.get(), q);
    const auto solution = SolveIk(robot, d.get(), target, seed);
    if (!solution) continue;
    ++solved;
    const Eigen::Isometry3d reached = robot.EndEffectorPose(d.get(), *solution);
    EXPECT_LT((reached.translation() - target.translation()).norm(), 1e-4);
    EXPECT_LT(Eigen::AngleAxisd(reached.linear() * target.linear().transpose()).angle(), 1e-3);
    EXPECT_TRUE(((solution->array() >= robot.lower_limits().array()) &&
                 (solution->array() <= robot.upper_limits().array())).all());
  }
  EXPECT_GE(solved, 18);
}

TEST(Ik, FrozenJointKeepsItsSeedValue) {
  const Robot robot = Robot::Load(SourcePath("scenes/tabletop_pole.xml"));
  DataPtr d = robot.MakeData();
  const Eigen::VectorXd home = robot.HomeArm();
  // a pose reachable without moving s0
  Eigen::VectorXd moved = home;
  moved.tail<6>() += Eigen::VectorXd::Constant(6, 0.1);
  const Eigen::Isometry3d target = robot.EndEffectorPose(d.get(), moved);
  std::vector<bool> frozen(7, false);
  frozen[0] = true;
  const auto q = SolveIk(robot, d.get(), target, home, IkSettings{}, frozen);
  ASSERT_TRUE(q.has_value());
  EXPECT_EQ((*q)[0], home[0]);
}

void ExpectValidQueries(const CollisionChecker& checker, const std::vector<Query>& queries) {
  const Robot& robot = checker.robot();
  DataPtr d = robot.MakeData();
  const QuerySettings settings;
  for (const Query& q : queries) {
    for (const Eigen::VectorXd* c : {&q.start, &q.goal}) {
      EXPECT_FALSE(checker.InCollision(*c));
      EXPECT_TRUE(((c->array() - robot.lower_limits().array()) >= settings.limit_clearance - 1e-12).all());
      EXPECT_TRUE(((robot.upper_limits().array() - c->array()) >= settings.limit_clearance - 1e-12).all());
    }
    EXPECT_LT((robot.EndEffectorPose(d.get(), q.start).translation() - q.start_ee).norm(), 1e-12);
    EXPECT_LT((robot.EndEffectorPose(d.get(), q.goal).translation() - q.goal_ee).norm(), 1e-12);
    // the gripper points down within the tilt
    for (const Eigen::VectorXd* c : {&q.start, &q.goal}) {
      const Eigen::Vector3d z = robot.EndEffectorPose(d.get(), *c).linear().col(2);
      EXPECT_LE(std::acos(std::clamp(-z.z(), -1.0, 1.0)), settings.max_tilt + 1e-3);
    }
  }
}

TEST(Queries, PoleSceneStartAndGoalOnOppositeSides) {
  const Robot robot = Robot::Load(SourcePath("scenes/tabletop_pole.xml"));
  const CollisionChecker checker(robot);
  ASSERT_EQ(DetectSceneKind(robot.model()), SceneKind::kPole);
  const auto queries = SampleQueries(checker, 6, 42);
  ASSERT_EQ(queries.size(), 6u);
  ExpectValidQueries(checker, queries);
  for (const Query& q : queries) {
    // the pole stands at y = -0.35
    EXPECT_GT(std::abs(q.start_ee.y() - q.goal_ee.y()), 0.2);
    EXPECT_LT(std::min(q.start_ee.y(), q.goal_ee.y()), -0.45 + 1e-9);
    EXPECT_GT(std::max(q.start_ee.y(), q.goal_ee.y()), -0.25 - 1e-9);
  }
  // same seed, same queries; another seed, others
  const auto again = SampleQueries(checker, 6, 42);
  for (size_t k = 0; k < queries.size(); ++k) {
    EXPECT_EQ(queries[k].start, again[k].start);
    EXPECT_EQ(queries[k].goal, again[k].goal);
  }
  EXPECT_NE(SampleQueries(checker, 1, 43)[0].start, queries[0].start);
}

TEST(Queries, ContainerSceneGoalInsideTheContainer) {
  const Robot robot = Robot::Load(SourcePath("scenes/tabletop_container.xml"));
  const CollisionChecker checker(robot);
  ASSERT_EQ(DetectSceneKind(robot.model()), SceneKind::kContainer);
  const auto queries = SampleQueries(checker, 4, 7);
  ExpectValidQueries(checker, queries);
  for (const Query& q : queries) {
    // inner walls at x 0.565..0.835, y -0.485..-0.215, floor top -0.135; 0.06 m inset
    EXPECT_GE(q.goal_ee.x(), 0.625 - 1e-9);
    EXPECT_LE(q.goal_ee.x(), 0.775 + 1e-9);
    EXPECT_GE(q.goal_ee.y(), -0.425 - 1e-9);
    EXPECT_LE(q.goal_ee.y(), -0.275 + 1e-9);
    EXPECT_GE(q.goal_ee.z(), -0.075 - 1e-9);
    EXPECT_LE(q.goal_ee.z(), -0.015 + 1e-9);
    // the start is not above the container
    const bool above = std::abs(q.start_ee.x() - 0.70) < 0.20 && std::abs(q.start_ee.y() + 0.35) < 0.20;
    EXPECT_FALSE(above);
  }
}

TEST(Queries, NearLimitQueriesHaveAJointInTheOuterBand) {
  const Robot robot = Robot::Load(SourcePath("scenes/tabletop_pole.xml"));
  const CollisionChecker checker(robot);
  QuerySettings settings;
  settings.near_limit_share = 1.0;
  const auto queries = SampleQueries(checker, 3, 5, settings);
  for (const Query& q : queries) {
    EXPECT_TRUE(q.near_limit);
    bool in_band = false;
    for (const Eigen::VectorXd* c : {&q.start, &q.goal}) {
      const Eigen::ArrayXd range = robot.upper_limits() - robot.lower_limits();
      const Eigen::ArrayXd to_limit =
          (c->array() - robot.lower_limits().array()).min(robot.upper_limits().array() - c->array());
      in_band |= (to_limit <= 0.1 * range + 1e-9).any();
    }
    EXPECT_TRUE(in_band);
  }
}

TEST(Queries, JsonRoundTripAndErrors) {
  const Robot robot = Robot::Load(SourcePath("scenes/tabletop_pole.xml"));
  const CollisionChecker checker(robot);
  const auto queries = SampleQueries(checker, 2, 3);
  const auto back = QueriesFromJson(QueriesToJson(queries), robot, "q.json");
  ASSERT_EQ(back.size(), 2u);
  EXPECT_LT((back[1].goal - queries[1].goal).norm(), 1e-15);
  EXPECT_LT((back[0].start_ee - queries[0].start_ee).norm(), 1e-15);

  auto message = [&](const std::string& text) {
    try {
      QueriesFromJson(text, robot, "q.json");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message("[{").find("q.json: not valid JSON"), std::string::npos);
  EXPECT_EQ(message("{}"), "q.json: expected a JSON array of queries");
  EXPECT_EQ(message(R"([{"start": [0,0,0,0,0,0,0]}])"), "q.json: query 0: missing field 'goal'");
  EXPECT_NE(message(R"([{"start": [0,0,0], "goal": [0,0,0,0,0,0,0]}])").find("expected 7 joint values, got 3"),
            std::string::npos);
  EXPECT_NE(message(R"([{"start": [0,"a",0,0,0,0,0], "goal": [0,0,0,0,0,0,0]}])").find("start[1] is not a number"),
            std::string::npos);
  EXPECT_NE(message(R"([{"start": [0,9,0,0,0,0,0], "goal": [0,0,0,0,0,0,0]}])").find("outside its limits"),
            std::string::npos);
}

}  // namespace
}  // namespace pchekov
