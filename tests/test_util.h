// Helpers shared by the tests: temporary files, the repository's scenes, running a command, a
// small inline arm, editing a file's text.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "pchekov/io.h"

namespace pchekov::test {

// Writes `content` to a fresh file under /tmp and returns its path; removed at destruction.
class TempFile {
 public:
  explicit TempFile(const std::string& content, const std::string& suffix = ".xml") {
    static int counter = 0;
    path_ = "/tmp/pchekov_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++) +
            suffix;
    std::ofstream(path_) << content;
  }
  ~TempFile() { std::remove(path_.c_str()); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// `text` with its first `from` replaced by `to`; a test failure when it has none.
inline std::string ReplaceFirst(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "no '" << from << "' to replace";
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

inline std::string SourcePath(const std::string& relative) {
  return std::string(PCHEKOV_SOURCE_DIR) + "/" + relative;
}

// What a shell command printed and its exit status (-1 when it did not exit normally).
struct CommandResult {
  int status = -1;
  std::string out, err;
};

inline CommandResult RunCommand(const std::string& command) {
  const TempFile err_file("", ".err");
  CommandResult r;
  FILE* pipe = popen((command + " 2>" + err_file.path()).c_str(), "r");
  if (!pipe) return r;
  char buffer[4096];
  size_t n;
  while ((n = fread(buffer, 1, sizeof(buffer), pipe)) > 0) r.out.append(buffer, n);
  const int status = pclose(pipe);
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = ReadFile(err_file.path());
  return r;
}

// The opening of an inline MJCF for a 7-joint arm named like Baxter's right arm: compiler
// settings, the arm's declaration (its joints, end-effector site `right_gripper`, velocity
// limits of 1.5 rad/s and Baxter's noise model), `custom` (more <custom> entries), and the
// contype scheme of the Baxter model (world 1/2, class "arm" 2/7), up to and including the
// opening <worldbody> line.
inline std::string ArmXmlOpening(const std::string& custom = "") {
  return R"(
<mujoco>
  <compiler angle="radian" autolimits="true"/>
  <custom>
    <text name="pchekov:arm:right:joints" data="right_s0 right_s1 right_e0 right_e1 right_w0 right_w1 right_w2"/>
    <text name="pchekov:arm:right:end_effector" data="right_gripper"/>
    <numeric name="pchekov:arm:right:velocity_limits" data="1.5 1.5 1.5 1.5 1.5 1.5 1.5"/>
    <numeric name="pchekov:noise:initial_position_std" data="0.0125"/>
    <numeric name="pchekov:noise:initial_velocity_std" data="0.0125"/>
    <numeric name="pchekov:noise:acceleration_psd" data="7.8125e-4"/>
    <numeric name="pchekov:noise:camera_position_std" data="0.0125"/>
    <numeric name="pchekov:noise:camera_orientation_std" data="0.0625"/>
    <numeric name="pchekov:noise:encoder_std" data="0.025"/>
)" + custom + R"(  </custom>
  <default>
    <geom contype="1" conaffinity="2"/>
    <default class="arm"><geom contype="2" conaffinity="7"/></default>
  </default>
  <worldbody>
)";
}

// A 7-joint arm named like Baxter's right arm, made of a chain of hinges at the origin that ends
// in a probe body carrying one geom (`probe`, XML attributes given), plus world obstacles
// (`obstacles`, XML) and more <custom> entries (`custom`). Contype scheme as in the Baxter
// model: world 1/2, arm 2/7.
inline std::string ProbeArmXml(const std::string& probe, const std::string& obstacles,
                               const std::string& custom = "") {
  std::string xml = ArmXmlOpening(custom) + obstacles + R"(
    <body name="l1">
      <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
      <joint name="right_s0" axis="0 0 1" range="-3 3"/>
      <body name="l2" pos="0 0 0.1">
        <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
        <joint name="right_s1" axis="0 1 0" range="-1.5 1.5"/>
        <body name="l3" pos="0.1 0 0">
          <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
          <joint name="right_e0" axis="1 0 0" range="-3 3"/>
          <body name="l4" pos="0.1 0 0">
            <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
            <joint name="right_e1" axis="0 1 0" range="-1.5 1.5"/>
            <body name="l5" pos="0.1 0 0">
              <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
              <joint name="right_w0" axis="1 0 0" range="-3 3"/>
              <body name="l6" pos="0.05 0 0">
                <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
                <joint name="right_w1" axis="0 0 1" range="-1.5 1.5"/>
                <body name="l7" pos="0.05 0 0">
                  <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
                  <joint name="right_w2" axis="1 0 0" range="-3 3"/>
                  <geom name="probe" class="arm" )" + probe + R"(/>
                  <site name="right_gripper" pos="0.05 0 0"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <keyframe><key name="home" qpos="0 0 0 0 0 0 0"/></keyframe>
</mujoco>
)";
  return xml;
}

}  // namespace pchekov::test
