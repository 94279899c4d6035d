#include "pchekov/time_scaling.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "pchekov/error.h"
#include "test_util.h"

namespace pchekov {
namespace {

class TimeScaling : public ::testing::Test {
 protected:
  TimeScaling() : robot_(Robot::Load(test::SourcePath("scenes/tabletop_pole.xml"))) {}

  // a fast two-configuration motion through a bent middle waypoint
  Trajectory FastMotion(double dt) const {
    Eigen::VectorXd a = robot_.HomeArm(), b = a, c = a;
    b << 0.3, -0.4, 0.5, 1.2, -0.6, 0.8, 0.4;
    c << 0.7, -0.1, 0.9, 0.6, 0.5, 1.2, -0.5;
    return TimeParameterize({a, b, c, b}, dt);
  }

  // the largest share of its budget any joint's motion torque takes, at waypoints and midpoints
  double PeakShare(const Trajectory& tr) const {
    DataPtr d = robot_.MakeData();
    double peak = 0;
    for (int p = 0; p < 2 * tr.size() - 1; ++p) {
      const TrajectoryPoint x = Sample(tr, 0.5 * p * tr.dt);
      const TorqueSplit tau = ArmTorques(robot_, d.get(), x.q, x.qd, x.qdd);
      for (int i = 0; i < robot_.dof(); ++i) {
        const double budget = robot_.torque_limits()[i] - std::abs(tau.hold[i]);
        peak = std::max(peak, (std::abs(tau.damping[i]) + std::abs(tau.dynamic[i])) / budget);
      }
    }
    return peak;
  }

  Robot robot_;
};

// The split's parts add up to MuJoCo's own inverse dynamics (contacts off), less the executor's
// implicit-damping term h D qdd, which mj_inverse does not apply.
TEST_F(TimeScaling, SplitSumsToInverseDynamics) {
  const Trajectory tr = FastMotion(0.2);
  const TrajectoryPoint x = Sample(tr, 0.3);
  DataPtr d = robot_.MakeData();
  const TorqueSplit tau = ArmTorques(robot_, d.get(), x.q, x.qd, x.qdd);

  mjModel* m = mj_copyModel(nullptr, robot_.model());
  m->opt.disableflags |= mjDSBL_CONTACT;
  mjData* inv = mj_makeData(m);
  mju_copy(inv->qpos, robot_.home_qpos().data(), m->nq);
  robot_.SetArm(inv, x.q);
  for (int i = 0; i < 7; ++i) {
    inv->qvel[robot_.dof_address()[i]] = x.qd[i];
    inv->qacc[robot_.dof_address()[i]] = x.qdd[i];
  }
  mj_inverse(m, inv);
  for (int i = 0; i < 7; ++i) {
    const int v = robot_.dof_address()[i];
    const double implicit = m->opt.timestep * m->dof_damping[v] * x.qdd[i];
    EXPECT_NEAR(tau.hold[i] + tau.damping[i] + tau.dynamic[i] - implicit, inv->qfrc_inverse[v],
                1e-8 * (1 + std::abs(inv->qfrc_inverse[v])))
        << robot_.joint_names()[i];
  }
  EXPECT_GT(tau.hold.cwiseAbs().maxCoeff(), 1.0);  // gravity is in it
  mj_deleteData(inv);
  mj_deleteModel(m);
}

// Slowing the motion by k divides the damping part by k and the dynamic part by k^2; the hold
// part does not change.
TEST_F(TimeScaling, PartsScaleWithTheSlowdown) {
  const Trajectory fast = FastMotion(0.2), slow = FastMotion(0.2 * 3);
  DataPtr d = robot_.MakeData();
  const TrajectoryPoint x = Sample(fast, 0.3), y = Sample(slow, 0.9);
  ASSERT_LT((x.q - y.q).norm(), 1e-12);
  const TorqueSplit a = ArmTorques(robot_, d.get(), x.q, x.qd, x.qdd);
  const TorqueSplit b = ArmTorques(robot_, d.get(), y.q, y.qd, y.qdd);
  EXPECT_LT((a.hold - b.hold).norm(), 1e-9);
  EXPECT_LT((a.damping / 3 - b.damping).norm(), 1e-9);
  EXPECT_LT((a.dynamic / 9 - b.dynamic).norm(), 1e-9);
  EXPECT_GT(a.damping.norm(), 0);
  EXPECT_GT(a.dynamic.norm(), 0);
}

// The returned spacing is the smallest that keeps every joint within the share: at it, the
// tightest joint uses exactly `fraction` of its budget.
TEST_F(TimeScaling, FastMotionIsSlowedUntilTheTightestJointUsesTheShare) {
  const Trajectory fast = FastMotion(0.1);
  ASSERT_GT(PeakShare(fast), 0.5);
  for (double fraction : {0.5, 0.8}) {
    const double dt = TorqueFeasibleDt(robot_, fast, fraction);
    EXPECT_GT(dt, fast.dt);
    EXPECT_NEAR(PeakShare(FastMotion(dt)), fraction, 1e-9) << fraction;
  }
}

TEST_F(TimeScaling, SlowMotionKeepsItsSpacing) {
  const Trajectory slow = FastMotion(2.0);
  ASSERT_LT(PeakShare(slow), 0.5);
  EXPECT_EQ(TorqueFeasibleDt(robot_, slow, 0.5), 2.0);
}

TEST_F(TimeScaling, BadInputIsNamed) {
  const Trajectory tr = FastMotion(0.2);
  for (double fraction : {0.0, -0.1, 1.5, std::nan("")}) {
    try {
      TorqueFeasibleDt(robot_, tr, fraction);
      ADD_FAILURE() << "no error for fraction " << fraction;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("fraction"), std::string::npos) << e.what();
    }
  }
  Trajectory broken = tr;
  broken.qdd.pop_back();
  EXPECT_THROW(TorqueFeasibleDt(robot_, broken, 0.5), Error);
}

}  // namespace
}  // namespace pchekov
