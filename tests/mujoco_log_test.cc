// MuJoCo's errors become pchekov::Error and its warnings go to the log, never exit or stdout.
#include "pchekov/mujoco_log.h"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <string>
#include <thread>

#include "pchekov/error.h"
#include "pchekov/robot.h"
#include "test_util.h"

namespace pchekov {
namespace {

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

Robot LoadProbe() {
  static const test::TempFile file(test::ProbeArmXml("type='sphere' size='0.03'", ""));
  return Robot::Load(file.path());
}

TEST(MujocoLog, RobotLoadInstallsTheHandlersOnce) {
  const Robot robot = LoadProbe();
  EXPECT_TRUE(MujocoHandlersInstalled());
  // a second install (or a second load) keeps the same handlers
  void (*error)(const char*) = mju_user_error;
  void (*warning)(const char*) = mju_user_warning;
  InstallMujocoHandlers();
  const Robot again = LoadProbe();
  EXPECT_EQ(mju_user_error, error);
  EXPECT_EQ(mju_user_warning, warning);
}

TEST(MujocoLog, ErrorThrowsInsteadOfExiting) {
  InstallMujocoHandlers();
  try {
    mju_error_i("pchekov test error %d", 42);
    FAIL() << "mju_error returned";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "MuJoCo error: pchekov test error 42");
  }
}

TEST(MujocoLog, StackOverflowInsideMujocoIsAnErrorAndTheDataCanBeReset) {
  const Robot robot = LoadProbe();
  DataPtr d = robot.MakeData();
  const int mark = d->pstack;
  std::string message;
  try {
    // far more than the arena: MuJoCo's own check calls mju_error from inside the library
    mj_stackAlloc(d.get(), std::numeric_limits<int>::max() / 2);
  } catch (const Error& e) {
    message = e.what();
  }
  ASSERT_FALSE(message.empty()) << "mj_stackAlloc did not raise an error";
  EXPECT_EQ(message.rfind("MuJoCo error: ", 0), 0u) << message;
  EXPECT_NE(Lower(message).find("stack"), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  // the process goes on: the data is usable after a reset
  mj_resetData(robot.model(), d.get());
  EXPECT_EQ(d->pstack, mark);
  mj_forward(robot.model(), d.get());
  EXPECT_TRUE(std::isfinite(d->xpos[3 * (robot.model()->nbody - 1) + 2]));
}

TEST(MujocoLog, ErrorsOnTwoThreadsEachReachTheirOwnCaller) {
  InstallMujocoHandlers();
  std::string a, b;
  auto raise = [](int i, std::string* out) {
    for (int k = 0; k < 100; ++k) {
      try {
        mju_error_i("thread %d", i);
      } catch (const Error& e) {
        *out = e.what();
      }
    }
  };
  std::thread ta(raise, 1, &a), tb(raise, 2, &b);
  ta.join();
  tb.join();
  EXPECT_EQ(a, "MuJoCo error: thread 1");
  EXPECT_EQ(b, "MuJoCo error: thread 2");
}

// the test binary keeps spdlog's default logger (stdout; the CLI logs to stderr), so the warning
// shows up on stdout in spdlog's format, once, and not in MuJoCo's own "WARNING: ..." printf
TEST(MujocoLog, WarningGoesThroughSpdlog) {
  const Robot robot = LoadProbe();
  const mjModel* m = robot.model();
  DataPtr d = robot.MakeData();
  const long before = MujocoWarningCount();
  // a non-finite position: mj_step warns (bad qpos) and resets the state
  d->qpos[0] = std::numeric_limits<double>::quiet_NaN();
  testing::internal::CaptureStdout();
  mj_step(m, d.get());
  std::fflush(stdout);
  const std::string out = testing::internal::GetCapturedStdout();
  EXPECT_NE(out.find("[warning] MuJoCo warning: Nan, Inf or huge value in QPOS at DOF 0"),
            std::string::npos) << out;
  EXPECT_EQ(out.find("WARNING: "), std::string::npos) << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
  EXPECT_EQ(MujocoWarningCount(), before + 1);
  EXPECT_GT(d->warning[mjWARN_BADQPOS].number, 0);
  EXPECT_TRUE(std::isfinite(d->qpos[0]));
}

}  // namespace
}  // namespace pchekov
