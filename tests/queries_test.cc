#include "pchekov/queries.h"

#include <gtest/gtest.h>

#include <random>

#include "pchekov/error.h"
#include "pchekov/ik.h"
#include "pchekov/io.h"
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
  const QueryRegions regions = SceneQueryRegions(robot);
  for (const Query& q : queries) {
    for (const Eigen::VectorXd* c : {&q.start, &q.goal}) {
      EXPECT_FALSE(checker.InCollision(*c));
      EXPECT_TRUE(((c->array() - robot.lower_limits().array()) >= settings.limit_clearance - 1e-12).all());
      EXPECT_TRUE(((robot.upper_limits().array() - c->array()) >= settings.limit_clearance - 1e-12).all());
    }
    EXPECT_LT((robot.EndEffectorPose(d.get(), q.start).translation() - q.start_ee).norm(), 1e-12);
    EXPECT_LT((robot.EndEffectorPose(d.get(), q.goal).translation() - q.goal_ee).norm(), 1e-12);
    // the approach axis points along the scene's direction within the tilt
    for (const Eigen::VectorXd* c : {&q.start, &q.goal}) {
      const Eigen::Vector3d a = robot.EndEffectorPose(d.get(), *c).linear() * robot.approach_axis();
      const double cos_tilt = a.dot(regions.approach_direction);
      EXPECT_LE(std::acos(std::clamp(cos_tilt, -1.0, 1.0)), regions.max_tilt + 1e-3);
    }
  }
}

TEST(Queries, PoleSceneStartAndGoalOnOppositeSides) {
  const Robot robot = Robot::Load(SourcePath("scenes/tabletop_pole.xml"));
  const CollisionChecker checker(robot);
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
  EXPECT_NE(message(R"([{"start": [0,"a",0,0,0,0,0], "goal": [0,0,0,0,0,0,0]}])").find("field 'start[1]' is not a finite number"),
            std::string::npos);
  EXPECT_NE(message(R"([{"start": [0,9,0,0,0,0,0], "goal": [0,0,0,0,0,0,0]}])").find("outside its limits"),
            std::string::npos);
}


// the scenes' declared regions give the committed experiments' queries, bit for bit
TEST(Queries, DeclaredRegionsReproduceTheCommittedExperimentsQueries) {
  for (const char* name : {"pole", "container"}) {
    const Robot robot = Robot::Load(SourcePath(std::string("scenes/tabletop_") + name + ".xml"));
    const CollisionChecker checker(robot);
    const std::string file = SourcePath(std::string("results/") + name + "/queries.json");
    const std::vector<Query> committed = QueriesFromJson(ReadFile(file), robot, file);
    ASSERT_GE(committed.size(), 50u);
    const std::vector<Query> sampled = SampleQueries(checker, 50, 1);
    for (size_t k = 0; k < sampled.size(); ++k) {
      EXPECT_EQ(sampled[k].start, committed[k].start) << name << " query " << k;
      EXPECT_EQ(sampled[k].goal, committed[k].goal) << name << " query " << k;
      EXPECT_EQ(sampled[k].near_limit, committed[k].near_limit) << name << " query " << k;
    }
  }
}

std::string RegionError(const std::string& custom) {
  test::TempFile file(test::ProbeArmXml("type='sphere' size='0.02'", "", custom));
  const Robot robot = Robot::Load(file.path());
  try {
    SceneQueryRegions(robot);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Queries, BadRegionsNameTheEntry) {
  const std::string start = "<numeric name=\"pchekov:queries:start_region\" data=\"0.1 0.1 0.1 0.2 0.2 0.2\"/>\n";
  const std::string goal = "<numeric name=\"pchekov:queries:goal_region\" data=\"0.1 -0.2 0.1 0.2 -0.1 0.2\"/>\n";
  EXPECT_EQ(RegionError(start + goal), "");
  EXPECT_NE(RegionError(start).find("declares pchekov:queries:start_region but not "
                                    "pchekov:queries:goal_region; give both"),
            std::string::npos);
  EXPECT_NE(RegionError(start + "<numeric name=\"pchekov:queries:goal_region\" data=\"0 0 0 1 1\"/>")
                .find("pchekov:queries:goal_region: give 6 finite values"),
            std::string::npos);
  EXPECT_NE(RegionError(start + "<numeric name=\"pchekov:queries:goal_region\" data=\"0 0 0.3 1 1 0.2\"/>")
                .find("pchekov:queries:goal_region: the box is empty"),
            std::string::npos);
  EXPECT_NE(RegionError(start + goal + "<numeric name=\"pchekov:queries:max_tilt\" data=\"4\"/>")
                .find("pchekov:queries:max_tilt: give one angle in [0, pi]"),
            std::string::npos);
  EXPECT_NE(RegionError(start + goal + "<numeric name=\"pchekov:queries:approach_direction\" data=\"0 0 0\"/>")
                .find("pchekov:queries:approach_direction: give 3 finite values, not all 0"),
            std::string::npos);
  EXPECT_NE(RegionError(start + goal + "<text name=\"pchekov:queries:either_way\" data=\"yes\"/>")
                .find("pchekov:queries:either_way: write \"true\" or \"false\", not \"yes\""),
            std::string::npos);
}

// a region the arm cannot reach is refused with the region's name, not sampled forever
TEST(Queries, UnreachableRegionIsRefused) {
  const std::string custom =
      "<numeric name=\"pchekov:queries:start_region\" data=\"5 5 5 6 6 6\"/>\n"
      "<numeric name=\"pchekov:queries:goal_region\" data=\"5 5 5 6 6 6\"/>\n";
  test::TempFile file(test::ProbeArmXml("type='sphere' size='0.02'", "", custom));
  const Robot robot = Robot::Load(file.path());
  const CollisionChecker checker(robot);
  QuerySettings settings;
  settings.max_poses = 20;
  try {
    SampleQueries(checker, 1, 1, settings);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no collision-free start found in 20 sampled poses in "
                                         "pchekov:queries:start_region; check that the arm reaches"),
              std::string::npos)
        << e.what();
  }
}

// an approach axis other than the site's z, a direction other than down, and a region pair
// either way round: every query honours them
TEST(Queries, ApproachAxisAndDirectionAreHonoured) {
  const std::string custom =
      "<numeric name=\"pchekov:arm:right:approach_axis\" data=\"1 0 0\"/>\n"
      "<numeric name=\"pchekov:queries:start_region\" data=\"0.36 0.03 0.07 0.40 0.07 0.11\"/>\n"
      "<numeric name=\"pchekov:queries:goal_region\" data=\"0.36 -0.07 0.07 0.40 -0.03 0.11\"/>\n"
      "<numeric name=\"pchekov:queries:approach_direction\" data=\"1 0 0\"/>\n"
      "<numeric name=\"pchekov:queries:max_tilt\" data=\"0.6\"/>\n"
      "<text name=\"pchekov:queries:either_way\" data=\"true\"/>\n";
  test::TempFile file(test::ProbeArmXml("type='sphere' size='0.02'", "", custom));
  const Robot robot = Robot::Load(file.path());
  const CollisionChecker checker(robot);
  const QueryRegions regions = SceneQueryRegions(robot);
  ASSERT_TRUE(regions.declared);
  ASSERT_TRUE(regions.either_way);
  QuerySettings settings;
  settings.near_limit_share = 0;
  settings.max_poses = 2000;
  const auto queries = SampleQueries(checker, 8, 2, settings);
  ExpectValidQueries(checker, queries);
  int starts_on_left = 0;
  for (const Query& q : queries) {
    const bool start_left = regions.start.Contains(q.start_ee);
    EXPECT_TRUE(start_left ? regions.goal.Contains(q.goal_ee) : regions.goal.Contains(q.start_ee) &&
                                                                    regions.start.Contains(q.goal_ee));
    starts_on_left += start_left;
  }
  EXPECT_GT(starts_on_left, 0);  // both ways round, with 8 fair coins and this seed
  EXPECT_LT(starts_on_left, 8);
}

// without declared regions: anywhere within the arm's reach, in any orientation
TEST(Queries, UndeclaredRegionsComeFromTheArmsReach) {
  test::TempFile file(test::ProbeArmXml("type='sphere' size='0.02'", ""));
  const Robot robot = Robot::Load(file.path());
  const QueryRegions regions = SceneQueryRegions(robot);
  EXPECT_FALSE(regions.declared);
  // the probe arm's first joint is at the origin, and bodies l2..l7 sit 0.1, 0.1, 0.1, 0.1,
  // 0.05 and 0.05 m down the chain, the site 0.05 m past l7: 0.55 m of reach
  EXPECT_NEAR(regions.start.hi.x(), 0.55, 1e-12);
  EXPECT_NEAR(regions.start.lo.z(), -0.55, 1e-12);
  EXPECT_EQ(regions.max_tilt, M_PI);
  const CollisionChecker checker(robot);
  const auto queries = SampleQueries(checker, 3, 4);
  ExpectValidQueries(checker, queries);
}

}  // namespace
}  // namespace pchekov
