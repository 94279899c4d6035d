// Termination and Cancellation (context.h), and the long calls that obey them.
#include "pchekov/context.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <string>
#include <thread>

#include "pchekov/error.h"
#include "pchekov/executor.h"
#include "pchekov/lqg.h"
#include "pchekov/path.h"
#include "pchekov/pchekov.h"
#include "pchekov/planner.h"
#include "pchekov/queries.h"
#include "pchekov/risk.h"
#include "pchekov/trajopt.h"
#include "planning_scene.h"

namespace pchekov {
namespace {

// the message of the Stopped that f throws, or "" when it throws none
template <typename F>
std::string StoppedMessage(F f) {
  try {
    f();
  } catch (const Stopped& e) {
    return e.what();
  }
  return "";
}

TEST(Termination, DefaultNeverStops) {
  const Termination never;
  EXPECT_FALSE(never.Reached());
  EXPECT_FALSE(never.cancelled());
  EXPECT_TRUE(std::isinf(never.seconds_left()));
  EXPECT_NO_THROW(never.Check("f"));
  EXPECT_TRUE(std::isinf(Termination::After(1e9).seconds_left()));  // the CLI's "no limit"
}

TEST(Termination, DeadlinePassesAndWithinTakesTheSooner) {
  const Termination past = Termination::After(0);
  EXPECT_TRUE(past.Reached());
  EXPECT_FALSE(past.cancelled());
  EXPECT_EQ(past.seconds_left(), 0);
  EXPECT_EQ(StoppedMessage([&] { past.Check("Solve"); }), "Solve: time limit reached");

  const Termination hour = Termination::After(3600);
  EXPECT_FALSE(hour.Reached());
  EXPECT_GT(hour.seconds_left(), 3599);
  EXPECT_LE(hour.seconds_left(), 3600);
  EXPECT_LE(hour.Within(5).seconds_left(), 5);     // the sooner: 5 s
  EXPECT_GT(hour.Within(1e9).seconds_left(), 3599);  // the sooner: the hour
  EXPECT_TRUE(hour.Within(0).Reached());

  const Termination soon = Termination::After(0.05);
  std::this_thread::sleep_for(std::chrono::milliseconds(80));
  EXPECT_TRUE(soon.Reached());
}

TEST(Termination, CopiesShareTheCancellation) {
  const Cancellation cancellation;
  const Termination t = Termination::After(3600).Or(cancellation);
  const Termination copy = t.Within(1800);
  const Termination unbounded = t.WithoutDeadline();
  EXPECT_TRUE(std::isinf(unbounded.seconds_left()));
  EXPECT_FALSE(copy.Reached());
  std::thread([cancellation] { cancellation.Request(); }).join();
  for (const Termination* each : {&t, &copy, &unbounded}) {
    EXPECT_TRUE(each->Reached());
    EXPECT_TRUE(each->cancelled());
    EXPECT_EQ(each->seconds_left(), 0);
  }
  EXPECT_EQ(StoppedMessage([&] { copy.Check("Execute"); }), "Execute: cancelled");
  // Stopped is an Error, so that callers catching Error see it
  EXPECT_THROW(copy.Check("x"), Error);
}

Termination Cancelled() {
  const Cancellation c;
  c.Request();
  return Termination().Or(c);
}

TEST(Context, PlannersReturnTheTimeLimitAndThrowOnCancellation) {
  const test::PlanningScene& scene = test::Scene("scenes/tabletop_pole.xml");
  const Query q = SampleQueries(scene.checker, 1, 3).at(0);
  const Chekov chekov(scene.checker, scene.roadmap);
  const PlanResult late = chekov.Plan(q.start, q.goal, {1, Termination::After(0)});
  EXPECT_EQ(late.status, PlanStatus::kTimeLimit) << late.message;
  EXPECT_EQ(late.seeds_tried, 0);
  EXPECT_EQ(StoppedMessage([&] { chekov.Plan(q.start, q.goal, {1, Cancelled()}); }),
            "Chekov::Plan: cancelled");
  const PChekov pchekov(scene.checker, scene.roadmap);
  EXPECT_EQ(StoppedMessage([&] { pchekov.Plan(q.start, q.goal, nullptr, {1, Cancelled()}); }),
            "PChekov::Plan: cancelled");
  // TrajOpt on its own: a cancelled context throws, a passed deadline is its time limit
  TrajOptProblem problem;
  problem.start = q.start;
  problem.goal = q.goal;
  problem.seed = {q.start, q.goal};
  EXPECT_EQ(StoppedMessage([&] { SolveTrajOpt(scene.checker, problem, {}, {1, Cancelled()}); }),
            "SolveTrajOpt: cancelled");
}

TEST(Context, RiskAndExecutionThrowWhenStopped) {
  const test::PlanningScene& scene = test::Scene("scenes/tabletop_pole.xml");
  const Robot& robot = scene.robot;
  const Eigen::VectorXd home = robot.HomeArm();
  Eigen::VectorXd goal = home;
  goal[0] += 0.2;
  const Trajectory nominal = TimeParameterize(Resample({home, goal}, 5), 0.1);
  const LqgResult lqg = ComputeLqgMp(robot, nominal, robot.noise());
  const auto covariances = lqg.PositionCovariances();
  EXPECT_EQ(StoppedMessage([&] {
              EstimateTrajectoryRisk(scene.checker, nominal, covariances, {}, {2, Cancelled()});
            }),
            "EstimateTrajectoryRisk: cancelled");
  EXPECT_EQ(StoppedMessage([&] {
              WaypointRisk(scene.checker, home, covariances[0], {}, {1, Termination::After(0)});
            }),
            "WaypointRisk: time limit reached");

  // a cancellation requested while the batch runs stops it before its last run
  ExecutionSettings settings;
  settings.runs = 400;
  const Cancellation cancellation;
  int done_when_stopped = 0;
  const std::string message = StoppedMessage([&] {
    Execute(robot, nominal, robot.noise(), lqg, settings,
            [&](int done, int) {
              done_when_stopped = done;
              cancellation.Request();
            },
            {2, Termination().Or(cancellation)});
  });
  EXPECT_EQ(message, "Execute: cancelled");
  EXPECT_GE(done_when_stopped, 1);
  EXPECT_LT(done_when_stopped, 400);
}

}  // namespace
}  // namespace pchekov
