// Progress of long commands on stderr, and MuJoCo's warnings silenced while they run.
#pragma once

#include <mujoco/mujoco.h>

#include <chrono>
#include <string>

namespace pchekov::cli {

// One updating bar on a terminal ("LABEL [####....] 40/100 UNIT, 12 s elapsed, ETA 18 s");
// elsewhere (a log file, CI) the plain lines the caller gives.
class ProgressReport {
 public:
  // `already` of `total` were done before this run (a resumed experiment): the pace counts the
  // rest only.
  ProgressReport(std::string label, std::string unit, int total, int already = 0);

  bool on_terminal() const { return tty_; }
  double elapsed() const;         // (s) since the report began
  double Eta(int finished) const;  // (s) left at this run's pace, `finished` of total done

  // The bar on a terminal; elsewhere `line`, when not empty, on a line of its own.
  void Update(int finished, const std::string& line);

  static std::string Duration(double seconds);  // "40 s", "12 min", "1.5 h"

 private:
  std::string label_, unit_;
  int total_, already_;
  bool tty_;
  std::chrono::steady_clock::time_point start_;
};

// Silences MuJoCo's warning callback for its lifetime (the executions record warnings per run).
class QuietMujocoWarnings {
 public:
  QuietMujocoWarnings() : previous_(mju_user_warning) { mju_user_warning = [](const char*) {}; }
  ~QuietMujocoWarnings() { mju_user_warning = previous_; }
  QuietMujocoWarnings(const QuietMujocoWarnings&) = delete;
  QuietMujocoWarnings& operator=(const QuietMujocoWarnings&) = delete;

 private:
  void (*previous_)(const char*);
};

}  // namespace pchekov::cli
