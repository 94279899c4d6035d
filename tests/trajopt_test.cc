#include "pchekov/trajopt.h"

#include <gtest/gtest.h>
#include <spdlog/spdlog.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>
#include <random>
#include <thread>

#include "pchekov/error.h"
#include "pchekov/queries.h"
#include "pchekov/roadmap.h"
#include "test_util.h"

namespace pchekov {
namespace {

using test::ProbeArmXml;
using test::TempFile;

// the probe capsule reaches 0.4..0.55 m out along the arm; a pole stands where s0 = 0 puts it
const char* kCapsuleProbe = R"(type="capsule" fromto="0 0 0 0.12 0 0" size="0.03")";
const char* kPole =
    R"(<geom name="pole" type="capsule" fromto="0.47 0 -0.4 0.47 0 0.25" size="0.04"/>)";
// a ball just below the probe's sweep: lifting the arm clears it
const char* kBall = R"(<geom name="ball" type="sphere" pos="0.47 0 0.05" size="0.06"/>)";

Eigen::VectorXd ArmQ(double s0, double s1 = 0, double e1 = 0) {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(7);
  q[0] = s0;
  q[1] = s1;
  q[3] = e1;
  return q;
}

struct Scene {
  explicit Scene(const std::string& obstacles, const char* probe = kCapsuleProbe)
      : file(ProbeArmXml(probe, obstacles)), robot(Robot::Load(file.path())), checker(robot) {}
  TempFile file;
  Robot robot;
  CollisionChecker checker;
};

TrajOptProblem StraightProblem(const Eigen::VectorXd& start, const Eigen::VectorXd& goal) {
  TrajOptProblem problem;
  problem.start = start;
  problem.goal = goal;
  problem.seed = {start, goal};
  return problem;
}

// the properties every successful solve must have
void ExpectValidTrajectory(const CollisionChecker& checker, const TrajOptProblem& problem,
                           const TrajOptSettings& settings, const TrajOptResult& r) {
  const Robot& robot = checker.robot();
  const Trajectory& traj = r.trajectory;
  ASSERT_EQ(traj.size(), settings.waypoints);
  ASSERT_EQ(static_cast<int>(r.clearance.size()), settings.waypoints);
  // start and goal exact (bitwise)
  EXPECT_TRUE((traj.q.front().array() == problem.start.array()).all());
  EXPECT_TRUE((traj.q.back().array() == problem.goal.array()).all());
  EXPECT_GE(traj.dt, settings.min_dt);
  // interior waypoints keep joint_limit_margin inside the limits, or at least as far as an end
  const Eigen::ArrayXd lower = (robot.lower_limits().array() + settings.joint_limit_margin)
                                   .min(problem.start.array()).min(problem.goal.array());
  const Eigen::ArrayXd upper = (robot.upper_limits().array() - settings.joint_limit_margin)
                                   .max(problem.start.array()).max(problem.goal.array());
  for (int t = 0; t < traj.size(); ++t) {
    EXPECT_TRUE((traj.q[t].array() >= lower - 1e-9).all()) << t;
    EXPECT_TRUE((traj.q[t].array() <= upper + 1e-9).all()) << t;
    // waypoint clearance (the reported one and an independent query)
    const double bound =
        settings.safety_distance + (problem.hit_in.empty() ? 0.0 : problem.hit_in[t]);
    EXPECT_GE(r.clearance[t], bound - 1e-4) << t;
    EXPECT_GE(checker.MinDistance(traj.q[t], 0.3), std::min(bound, 0.3) - 1e-4) << t;
    if (t + 1 < traj.size()) {
      // velocity limit per step
      const Eigen::ArrayXd step = (traj.q[t + 1] - traj.q[t]).cwiseAbs().array();
      const Eigen::ArrayXd limit =
          settings.velocity_fraction * robot.velocity_limits().array() * traj.dt;
      EXPECT_TRUE((step <= limit + 1e-6).all()) << t << ": " << step.transpose();
      // continuous-time check between waypoints
      EXPECT_TRUE(checker.CheckEdge(traj.q[t], traj.q[t + 1], settings.edge_resolution).valid)
          << "edge " << t;
    }
  }
}

TEST(TrajOpt, StraightSeedThroughObstacleSucceeds) {
  Scene scene(kBall);
  const TrajOptProblem problem = StraightProblem(ArmQ(-0.8), ArmQ(0.8));
  ASSERT_TRUE(scene.checker.InCollision(ArmQ(0)));
  const TrajOptSettings settings;
  const TrajOptResult r = SolveTrajOpt(scene.checker, problem, settings);
  ASSERT_EQ(r.status, TrajOptStatus::kSuccess) << r.message;
  ExpectValidTrajectory(scene.checker, problem, settings, r);
  EXPECT_GT(r.iterations, 0);
  EXPECT_LE(r.iterations, settings.max_iterations);
  EXPECT_GE(r.qp_iterations, r.iterations);  // every subproblem takes a solver iteration
  // the stages are disjoint parts of the solve
  EXPECT_GT(r.subproblem_seconds, 0);
  EXPECT_GT(r.distance_seconds, 0);
  EXPECT_GT(r.edge_check_seconds, 0);
  EXPECT_LE(r.subproblem_seconds + r.distance_seconds + r.edge_check_seconds, r.seconds);
  EXPECT_NEAR(r.cost, internal::TrajOptCost(r.trajectory.q, {}, settings), 1e-12);
  // velocities and accelerations are the spline's
  const Trajectory spline = TimeParameterize(r.trajectory.q, r.trajectory.dt);
  for (int t = 0; t < spline.size(); ++t) {
    EXPECT_EQ(spline.qd[t], r.trajectory.qd[t]);
    EXPECT_EQ(spline.qdd[t], r.trajectory.qdd[t]);
  }
  // re-solving from the solution (as p-Chekov does) keeps its waypoints and their numbering
  TrajOptProblem again = problem;
  again.seed = r.trajectory.q;
  const TrajOptResult r2 = SolveTrajOpt(scene.checker, again, settings);
  ASSERT_EQ(r2.status, TrajOptStatus::kSuccess) << r2.message;
  for (int t = 0; t < settings.waypoints; ++t) {
    EXPECT_LT((r2.trajectory.q[t] - r.trajectory.q[t]).norm(), 0.02) << t;
  }
  EXPECT_LE(r2.trajectory.dt, 1.05 * r.trajectory.dt);  // dt does not creep up per re-solve
  // a seed that is already free and straight is left straight
  const TrajOptProblem free = StraightProblem(ArmQ(0.5), ArmQ(1.5));
  const TrajOptResult f = SolveTrajOpt(scene.checker, free, settings);
  ASSERT_EQ(f.status, TrajOptStatus::kSuccess) << f.message;
  const Path straight = Resample({ArmQ(0.5), ArmQ(1.5)}, settings.waypoints);
  for (int t = 0; t < settings.waypoints; ++t) {
    EXPECT_LT((f.trajectory.q[t] - straight[t]).norm(), 1e-3) << t;
  }
}

// Clearing the ball takes a lift that the shortest motion shares between s1 (about 0.1 rad),
// e1 and the others; with s1's lower limit at -0.06 it uses s1 up to the limit, and the margin
// keeps it 0.05 rad away
TEST(TrajOpt, InteriorWaypointsKeepTheMarginFromJointLimits) {
  std::string xml = ProbeArmXml(kCapsuleProbe, kBall);
  const std::string s1_range = R"(name="right_s1" axis="0 1 0" range="-1.5 1.5")";
  ASSERT_NE(xml.find(s1_range), std::string::npos);
  xml.replace(xml.find(s1_range), s1_range.size(),
              R"(name="right_s1" axis="0 1 0" range="-0.06 1.5")");
  TempFile file(xml);
  const Robot robot = Robot::Load(file.path());
  const CollisionChecker checker(robot);
  const TrajOptProblem problem = StraightProblem(ArmQ(-0.8), ArmQ(0.8));
  auto lowest_s1 = [](const TrajOptResult& r) {
    double lowest = 0;
    for (const auto& q : r.trajectory.q) lowest = std::min(lowest, q[1]);
    return lowest;
  };
  TrajOptSettings no_margin;
  no_margin.joint_limit_margin = 0;
  const TrajOptResult at_limit = SolveTrajOpt(checker, problem, no_margin);
  ASSERT_EQ(at_limit.status, TrajOptStatus::kSuccess) << at_limit.message;
  EXPECT_LT(lowest_s1(at_limit), -0.06 + 0.05) << "the test needs a motion that uses the limit";
  TrajOptSettings margin;
  margin.joint_limit_margin = 0.05;
  const TrajOptResult kept = SolveTrajOpt(checker, problem, margin);
  ASSERT_EQ(kept.status, TrajOptStatus::kSuccess) << kept.message;
  ExpectValidTrajectory(checker, problem, margin, kept);
  EXPECT_GE(lowest_s1(kept), -0.06 + 0.05 - 1e-9);
  // a negative margin is refused by name
  TrajOptSettings bad;
  bad.joint_limit_margin = -0.01;
  const TrajOptResult refused = SolveTrajOpt(checker, problem, bad);
  EXPECT_EQ(refused.status, TrajOptStatus::kInvalidInput);
  EXPECT_NE(refused.message.find("joint_limit_margin"), std::string::npos) << refused.message;
}

// the alternative: the whole problem as one nlp (exact distances, fixed constraint set)
TEST(TrajOpt, WholeNlpAlternativeSucceeds) {
  Scene scene(kBall);
  const TrajOptProblem problem = StraightProblem(ArmQ(-0.8), ArmQ(0.8));
  TrajOptSettings settings;
  settings.whole_nlp = true;
  const TrajOptResult r = SolveTrajOpt(scene.checker, problem, settings);
  ASSERT_EQ(r.status, TrajOptStatus::kSuccess) << r.message;
  ExpectValidTrajectory(scene.checker, problem, settings, r);
}

// a tall pole: a straight seed through it is a local minimum (its distance gradients only push
// sideways, along the path); a seed over the top of it is refined into a valid trajectory
TEST(TrajOpt, SeedOverThePoleSucceeds) {
  Scene scene(kPole);
  TrajOptProblem problem = StraightProblem(ArmQ(-0.8), ArmQ(0.8));
  problem.seed = {problem.start, ArmQ(0, -0.8), problem.goal};
  const TrajOptSettings settings;
  const TrajOptResult r = SolveTrajOpt(scene.checker, problem, settings);
  ASSERT_EQ(r.status, TrajOptStatus::kSuccess) << r.message;
  ExpectValidTrajectory(scene.checker, problem, settings, r);
  // and is shorter than the seed
  EXPECT_LT(PathLength(r.trajectory.q), PathLength(problem.seed));
}

TEST(TrajOpt, CostGradientMatchesCentralDifferences) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal;
  Path q(6, Eigen::VectorXd(7));
  for (auto& w : q) {
    for (int i = 0; i < 7; ++i) w[i] = normal(rng);
  }
  TrajOptSettings settings;
  settings.penalty_weight = 2.0;
  settings.penalty_radius = 0.7;
  std::vector<ConfigurationPenalty> penalties(3);
  for (int k = 0; k < 3; ++k) {
    penalties[k].waypoint = 1 + k;
    penalties[k].q = q[1 + k] + 0.3 * Eigen::VectorXd::Random(7);
  }
  penalties[2].waypoint = 2;  // two penalties on one waypoint
  const Eigen::VectorXd g = internal::TrajOptCostGradient(q, penalties, settings);
  ASSERT_EQ(g.size(), 6 * 7);
  const double h = 1e-6;
  for (int t = 0; t < 6; ++t) {
    for (int i = 0; i < 7; ++i) {
      Path qp = q, qm = q;
      qp[t][i] += h;
      qm[t][i] -= h;
      const double fd = (internal::TrajOptCost(qp, penalties, settings) -
                         internal::TrajOptCost(qm, penalties, settings)) /
                        (2 * h);
      EXPECT_NEAR(g[t * 7 + i], fd, 1e-6 * std::max(1.0, std::abs(fd))) << t << "," << i;
    }
  }
  // the penalty term alone: weight at its centre, half of it e^-1/2 at one radius
  const Path at = {penalties[0].q, penalties[0].q};
  std::vector<ConfigurationPenalty> one = {{0, penalties[0].q}};
  EXPECT_NEAR(internal::TrajOptCost(at, one, settings), 2.0, 1e-12);
}

const internal::StateDistance* FindPair(const std::vector<internal::StateDistance>& ds,
                                        int geom_arm, int geom_other) {
  for (const auto& d : ds) {
    if (d.geom_arm == geom_arm && d.geom_other == geom_other) return &d;
  }
  return nullptr;
}

// the linearized distance at an interpolated state: gradients with respect to both waypoints
TEST(TrajOpt, InterpolatedStateGradientsMatchCentralDifferences) {
  Scene scene(std::string(kBall) +
              R"(<geom name="box" type="box" pos="0.3 0.35 0.1" size="0.05 0.05 0.2"/>)");
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  int tested = 0;
  for (int trial = 0; trial < 400 && tested < 40; ++trial) {
    Path q(3, Eigen::VectorXd(7));
    const Eigen::VectorXd centre = ArmQ(u(rng), 0.3 * u(rng), 0.3 * u(rng));
    for (auto& w : q) {
      for (int i = 0; i < 7; ++i) w[i] = centre[i] + 0.2 * u(rng);
    }
    const int a = trial % 2;
    const double s = trial % 3 == 0 ? 0.0 : 0.2 + 0.6 * (u(rng) + 1) / 2;
    const auto ds = internal::LinearizeState(scene.checker, q, a, s, 0.25);
    for (const auto& d : ds) {
      if (d.distance < 0.005) continue;  // stay where the distance is smooth
      // the gradients split the state's gradient by the interpolation weights
      if (s == 0) {
        EXPECT_TRUE(d.gradient_b.isZero(0));
      }
      const double h = 1e-6;
      bool smooth = true;
      Eigen::VectorXd fd_a(7), fd_b(7);
      for (int w = 0; w < 2 && smooth; ++w) {
        for (int i = 0; i < 7 && smooth; ++i) {
          Path qp = q, qm = q;
          qp[a + w][i] += h;
          qm[a + w][i] -= h;
          const auto dp = internal::LinearizeState(scene.checker, qp, a, s, 0.25);
          const auto dm = internal::LinearizeState(scene.checker, qm, a, s, 0.25);
          const auto* p = FindPair(dp, d.geom_arm, d.geom_other);
          const auto* m = FindPair(dm, d.geom_arm, d.geom_other);
          if (!p || !m) {
            smooth = false;
            break;
          }
          (w == 0 ? fd_a : fd_b)[i] = (p->distance - m->distance) / (2 * h);
        }
      }
      if (!smooth) continue;
      ++tested;
      EXPECT_LT((d.gradient_a - fd_a).cwiseAbs().maxCoeff(), 1e-5) << "s " << s;
      EXPECT_LT((d.gradient_b - fd_b).cwiseAbs().maxCoeff(), 1e-5) << "s " << s;
    }
  }
  EXPECT_GE(tested, 40);
}

TEST(TrajOpt, HitInRaisesClearanceAtItsWaypoint) {
  Scene scene(kBall);
  const TrajOptProblem base_problem = StraightProblem(ArmQ(-0.8), ArmQ(0.8));
  const TrajOptSettings settings;
  const TrajOptResult base = SolveTrajOpt(scene.checker, base_problem, settings);
  ASSERT_EQ(base.status, TrajOptStatus::kSuccess) << base.message;
  // the waypoint nearest the obstacle
  const int t = static_cast<int>(std::min_element(base.clearance.begin(), base.clearance.end()) -
                                 base.clearance.begin());
  ASSERT_GT(t, 0);
  ASSERT_LT(t, settings.waypoints - 1);
  EXPECT_LT(base.clearance[t], settings.safety_distance + 0.01);
  TrajOptProblem problem = base_problem;
  problem.hit_in.assign(settings.waypoints, 0.0);
  problem.hit_in[t] = 0.05;
  const TrajOptResult r = SolveTrajOpt(scene.checker, problem, settings);
  ASSERT_EQ(r.status, TrajOptStatus::kSuccess) << r.message;
  ExpectValidTrajectory(scene.checker, problem, settings, r);
  EXPECT_GE(r.clearance[t], settings.safety_distance + 0.05 - 1e-4);
  EXPECT_GT(r.clearance[t], base.clearance[t] + 0.03);
}

TEST(TrajOpt, PenaltyMovesWaypointAwayFromPenalizedConfiguration) {
  Scene scene(kBall);
  const TrajOptSettings settings;
  const TrajOptResult base =
      SolveTrajOpt(scene.checker, StraightProblem(ArmQ(-0.8), ArmQ(0.8)), settings);
  ASSERT_EQ(base.status, TrajOptStatus::kSuccess) << base.message;
  // as p-Chekov does: the previous solution is the seed, and its waypoint w is penalized
  const int w = 9;
  TrajOptProblem problem = StraightProblem(ArmQ(-0.8), ArmQ(0.8));
  problem.seed = base.trajectory.q;
  const TrajOptResult without = SolveTrajOpt(scene.checker, problem, settings);
  ASSERT_EQ(without.status, TrajOptStatus::kSuccess) << without.message;
  const Eigen::VectorXd p = base.trajectory.q[w];
  problem.penalties = {{w, p}};
  const TrajOptResult with = SolveTrajOpt(scene.checker, problem, settings);
  ASSERT_EQ(with.status, TrajOptStatus::kSuccess) << with.message;
  ExpectValidTrajectory(scene.checker, problem, settings, with);
  const double moved_without = (without.trajectory.q[w] - p).norm();
  const double moved_with = (with.trajectory.q[w] - p).norm();
  EXPECT_LT(moved_without, 0.02);
  EXPECT_GT(moved_with, 0.1);
  EXPECT_GT(moved_with, moved_without + 0.05);
  // the reported cost includes the penalty
  EXPECT_NEAR(with.cost, internal::TrajOptCost(with.trajectory.q, problem.penalties, settings),
              1e-12);
}

TEST(TrajOpt, InvalidInputIsReportedWithTheField) {
  Scene scene(kBall);
  const TrajOptSettings settings;
  const TrajOptProblem good = StraightProblem(ArmQ(-0.8), ArmQ(0.8));
  struct Case {
    std::string field;
    std::function<void(TrajOptProblem&, TrajOptSettings&)> edit;
  };
  const std::vector<Case> cases = {
      {"start has size 6", [](TrajOptProblem& p, TrajOptSettings&) { p.start.resize(6); }},
      {"goal[2] is not finite", [](TrajOptProblem& p, TrajOptSettings&) { p.goal[2] = NAN; }},
      {"start[1] = 2", [](TrajOptProblem& p, TrajOptSettings&) { p.start[1] = 2.0; }},
      {"goal[0] = -4", [](TrajOptProblem& p, TrajOptSettings&) { p.goal[0] = -4.0; }},
      {"seed has 1", [](TrajOptProblem& p, TrajOptSettings&) { p.seed.resize(1); }},
      {"seed[1] has size 3",
       [](TrajOptProblem& p, TrajOptSettings&) { p.seed[1] = Eigen::VectorXd::Zero(3); }},
      {"seed[0][4] is not finite",
       [](TrajOptProblem& p, TrajOptSettings&) { p.seed[0][4] = INFINITY; }},
      {"hit_in has size 5", [](TrajOptProblem& p, TrajOptSettings&) { p.hit_in.resize(5); }},
      {"hit_in[3] = -0.01",
       [](TrajOptProblem& p, TrajOptSettings& s) {
         p.hit_in.assign(s.waypoints, 0.0);
         p.hit_in[3] = -0.01;
       }},
      {"hit_in[2] = 0.5",
       [](TrajOptProblem& p, TrajOptSettings& s) {
         p.hit_in.assign(s.waypoints, 0.0);
         p.hit_in[2] = 0.5;
       }},
      {"penalties[0].waypoint = 20",
       [](TrajOptProblem& p, TrajOptSettings&) {
         p.penalties = {{20, Eigen::VectorXd::Zero(7)}};
       }},
      {"penalties[1].waypoint = -1",
       [](TrajOptProblem& p, TrajOptSettings&) {
         p.penalties = {{3, Eigen::VectorXd::Zero(7)}, {-1, Eigen::VectorXd::Zero(7)}};
       }},
      {"penalties[0].q has size 2",
       [](TrajOptProblem& p, TrajOptSettings&) {
         p.penalties = {{3, Eigen::VectorXd::Zero(2)}};
       }},
      {"settings.waypoints = 1", [](TrajOptProblem&, TrajOptSettings& s) { s.waypoints = 1; }},
      {"settings.safety_distance = -0.1",
       [](TrajOptProblem&, TrajOptSettings& s) { s.safety_distance = -0.1; }},
      {"settings.min_dt = 0", [](TrajOptProblem&, TrajOptSettings& s) { s.min_dt = 0; }},
  };
  for (const Case& c : cases) {
    TrajOptProblem problem = good;
    TrajOptSettings s = settings;
    c.edit(problem, s);
    const TrajOptResult r = SolveTrajOpt(scene.checker, problem, s);
    EXPECT_EQ(r.status, TrajOptStatus::kInvalidInput) << c.field;
    EXPECT_NE(r.message.find(c.field), std::string::npos) << r.message;
  }
  EXPECT_EQ(ToString(TrajOptStatus::kInvalidInput), "invalid input");
}

TEST(TrajOpt, StartInCollisionIsInfeasible) {
  Scene scene(kBall);
  const TrajOptResult r =
      SolveTrajOpt(scene.checker, StraightProblem(ArmQ(0), ArmQ(0.8)), TrajOptSettings{});
  EXPECT_EQ(r.status, TrajOptStatus::kInfeasible);
  EXPECT_NE(r.message.find("start is in collision"), std::string::npos) << r.message;
  EXPECT_EQ(r.trajectory.size(), TrajOptSettings{}.waypoints);
}

TEST(TrajOpt, EnclosedGoalFailsQuickly) {
  // a closed box shell (1 cm walls) around the probe at s0 = 0; the start is outside
  const char* shell = R"(
    <geom type="box" pos="0.46 0 0.21" size="0.13 0.1 0.01"/>
    <geom type="box" pos="0.46 0 -0.01" size="0.13 0.1 0.01"/>
    <geom type="box" pos="0.46 0.11 0.1" size="0.13 0.01 0.12"/>
    <geom type="box" pos="0.46 -0.11 0.1" size="0.13 0.01 0.12"/>
    <geom type="box" pos="0.32 0 0.1" size="0.01 0.1 0.12"/>
    <geom type="box" pos="0.60 0 0.1" size="0.01 0.1 0.12"/>)";
  Scene scene(shell);
  const Eigen::VectorXd goal = ArmQ(0);
  ASSERT_FALSE(scene.checker.InCollision(goal));
  const TrajOptProblem problem = StraightProblem(ArmQ(-1.2), goal);
  ASSERT_FALSE(scene.checker.InCollision(problem.start));
  // "quickly": it gives up by itself (penalty or iteration limit), not by the wall clock,
  // however slow the machine
  TrajOptSettings settings;
  settings.time_limit = 1e9;
  const TrajOptResult r = SolveTrajOpt(scene.checker, problem, settings);
  EXPECT_TRUE(r.status == TrajOptStatus::kInfeasible ||
              r.status == TrajOptStatus::kIterationLimit)
      << ToString(r.status) << ": " << r.message;
  EXPECT_LE(r.iterations, settings.max_iterations) << r.message;
  EXPECT_FALSE(r.message.empty());
}

// the built-in subproblem solver and Ipopt solve the same convex subproblems (Ipopt to a looser
// tolerance), so SCO takes nearly the same steps and ends at nearly the same trajectory
TEST(TrajOpt, IpoptSubproblemsReachTheSameTrajectory) {
  Scene scene(kPole);
  TrajOptProblem problem = StraightProblem(ArmQ(-0.8), ArmQ(0.8));
  problem.seed = {problem.start, ArmQ(0, -0.8), problem.goal};
  TrajOptSettings settings;
  settings.time_limit = 1e9;
  const TrajOptResult ipopt = SolveTrajOpt(scene.checker, problem, settings);
  settings.ipopt_subproblems = false;
  const TrajOptResult ours = SolveTrajOpt(scene.checker, problem, settings);
  ASSERT_EQ(ours.status, TrajOptStatus::kSuccess) << ours.message;
  ASSERT_EQ(ipopt.status, TrajOptStatus::kSuccess) << ipopt.message;
  ExpectValidTrajectory(scene.checker, problem, settings, ours);
  EXPECT_NEAR(ours.cost, ipopt.cost, 1e-5 * ipopt.cost);  // measured: 1.4e-7 of it
  double worst = 0;
  for (int t = 0; t < settings.waypoints; ++t) {
    worst = std::max(worst, (ours.trajectory.q[t] - ipopt.trajectory.q[t]).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-4) << "rad";  // measured: 1.3e-6
}

// with either subproblem solver (Ipopt's calls serialized, the built-in one's concurrent)
TEST(TrajOpt, ConcurrentSolvesOnOneCheckerMatchSequentialOnes) {
  Scene scene(kBall);
  const TrajOptProblem a = StraightProblem(ArmQ(-0.8), ArmQ(0.8));
  const TrajOptProblem b = StraightProblem(ArmQ(0.9, 0.1), ArmQ(-0.7, -0.1, 0.2));
  for (const bool ipopt : {true, false}) {
    SCOPED_TRACE(ipopt ? "ipopt" : "interior-point");
    // no wall-clock limit: slowed down (a sanitizer build, a loaded machine), the solves could
    // stop at the limit with other iterates than the sequential ones
    TrajOptSettings settings;
    settings.time_limit = 1e9;
    settings.ipopt_subproblems = ipopt;
    const TrajOptResult ra = SolveTrajOpt(scene.checker, a, settings);
    const TrajOptResult rb = SolveTrajOpt(scene.checker, b, settings);
    ASSERT_EQ(ra.status, TrajOptStatus::kSuccess) << ra.message;
    ASSERT_EQ(rb.status, TrajOptStatus::kSuccess) << rb.message;
    for (int round = 0; round < 3; ++round) {
      TrajOptResult ca, cb;
      std::thread ta([&] { ca = SolveTrajOpt(scene.checker, a, settings); });
      std::thread tb([&] { cb = SolveTrajOpt(scene.checker, b, settings); });
      ta.join();
      tb.join();
      ASSERT_EQ(ca.status, TrajOptStatus::kSuccess) << ca.message;
      ASSERT_EQ(cb.status, TrajOptStatus::kSuccess) << cb.message;
      EXPECT_EQ(ca.iterations, ra.iterations);
      EXPECT_EQ(cb.iterations, rb.iterations);
      for (int t = 0; t < settings.waypoints; ++t) {
        EXPECT_EQ(ca.trajectory.q[t], ra.trajectory.q[t]) << t;
        EXPECT_EQ(cb.trajectory.q[t], rb.trajectory.q[t]) << t;
      }
    }
  }
}

}  // namespace
}  // namespace pchekov
