#include "pchekov/baseline.h"

#include <gtest/gtest.h>

#include "pchekov/collision.h"
#include "pchekov/robot.h"
#include "test_util.h"

namespace pchekov {
namespace {

using test::ProbeArmXml;
using test::TempFile;

// the probe sphere (r = 0.02) swings on a 0.4 m arm about z; at s0 = 0 it would pass through a
// box standing at (0.4, 0, 0.1), so start (s0 = -0.6) and goal (s0 = +0.6) are not joined by the
// straight segment and the arm has to go over, under or around it
class RrtConnectTest : public ::testing::Test {
 protected:
  RrtConnectTest()
      : file_(ProbeArmXml(
            R"(type="sphere" size="0.02")",
            R"(<geom name="obstacle" type="box" pos="0.4 0 0.1" size="0.04 0.04 0.04"/>)")),
        robot_(Robot::Load(file_.path())),
        checker_(robot_) {
    start_ = Eigen::VectorXd::Zero(7);
    goal_ = Eigen::VectorXd::Zero(7);
    start_[0] = -0.6;
    goal_[0] = 0.6;
  }

  TempFile file_;
  Robot robot_;
  CollisionChecker checker_;
  Eigen::VectorXd start_, goal_;
};

TEST_F(RrtConnectTest, FindsValidPathWithExactEnds) {
  ASSERT_FALSE(checker_.InCollision(start_));
  ASSERT_FALSE(checker_.InCollision(goal_));
  ASSERT_FALSE(checker_.CheckEdge(start_, goal_, 0.01).valid);

  RrtConnectSettings settings;
  const RrtConnectResult result = PlanRrtConnect(checker_, start_, goal_, settings);
  ASSERT_TRUE(result.success) << result.message;
  ASSERT_GE(result.path.size(), 3u);  // the straight segment is blocked
  EXPECT_EQ(result.path.front(), start_);
  EXPECT_EQ(result.path.back(), goal_);
  for (size_t k = 0; k + 1 < result.path.size(); ++k) {
    EXPECT_TRUE(
        checker_.CheckEdge(result.path[k], result.path[k + 1], settings.edge_resolution).valid)
        << "segment " << k;
  }
  EXPECT_GT(result.plan_seconds, 0);
  EXPECT_GE(result.total_seconds, result.plan_seconds + result.simplify_seconds);
}

TEST_F(RrtConnectTest, SameSeedSamePath) {
  RrtConnectSettings settings;
  settings.seed = 7;
  const RrtConnectResult a = PlanRrtConnect(checker_, start_, goal_, settings);
  const RrtConnectResult b = PlanRrtConnect(checker_, start_, goal_, settings);
  ASSERT_TRUE(a.success) << a.message;
  ASSERT_TRUE(b.success) << b.message;
  ASSERT_EQ(a.path.size(), b.path.size());
  for (size_t k = 0; k < a.path.size(); ++k) EXPECT_EQ(a.path[k], b.path[k]) << "state " << k;
}

TEST_F(RrtConnectTest, SimplificationDoesNotLengthenPath) {
  RrtConnectSettings raw;
  raw.simplify = false;
  const RrtConnectResult a = PlanRrtConnect(checker_, start_, goal_, raw);
  const RrtConnectResult b = PlanRrtConnect(checker_, start_, goal_);
  ASSERT_TRUE(a.success) << a.message;
  ASSERT_TRUE(b.success) << b.message;
  EXPECT_EQ(a.simplify_seconds, 0);
  // same seed, so the same RRTConnect solution before simplification
  EXPECT_LE(PathLength(b.path), PathLength(a.path) + 1e-9);
}

TEST_F(RrtConnectTest, StartInCollisionIsAFailureNamingIt) {
  Eigen::VectorXd bad = Eigen::VectorXd::Zero(7);  // probe inside the box
  ASSERT_TRUE(checker_.InCollision(bad));
  const RrtConnectResult result = PlanRrtConnect(checker_, bad, goal_);
  EXPECT_FALSE(result.success);
  EXPECT_TRUE(result.path.empty());
  EXPECT_NE(result.message.find("start"), std::string::npos) << result.message;
  EXPECT_NE(result.message.find("collision"), std::string::npos) << result.message;
  EXPECT_NE(result.message.find("obstacle"), std::string::npos) << result.message;
}

TEST_F(RrtConnectTest, InvalidGoalIsAFailureNotAnException) {
  Eigen::VectorXd out_of_limits = goal_;
  out_of_limits[1] = 2.0;  // s1 range is [-1.5, 1.5]
  RrtConnectResult result;
  EXPECT_NO_THROW(result = PlanRrtConnect(checker_, start_, out_of_limits));
  EXPECT_FALSE(result.success);
  EXPECT_NE(result.message.find("goal"), std::string::npos) << result.message;
  EXPECT_NO_THROW(result = PlanRrtConnect(checker_, start_, Eigen::VectorXd::Zero(3)));
  EXPECT_FALSE(result.success);
}

}  // namespace
}  // namespace pchekov
