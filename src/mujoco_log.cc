#include "pchekov/mujoco_log.h"

#include <mujoco/mujoco.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <mutex>

#include "pchekov/error.h"

namespace pchekov {
namespace {

std::atomic<long> warning_count{0};

// MuJoCo's messages end in a newline now and then; keep the log and the error to one line
std::string OneLine(const char* message) {
  std::string text = message ? message : "(no message)";
  for (char& c : text) c = c == '\n' ? ' ' : c;
  while (!text.empty() && text.back() == ' ') text.pop_back();
  return text;
}

// must not return: MuJoCo carries on after mju_user_error returns. The exception unwinds
// through MuJoCo's C frames (built with unwind tables on Debian amd64, tested).
[[noreturn]] void ErrorHandler(const char* message) {
  const std::string text = OneLine(message);
  spdlog::error("MuJoCo error: {}", text);
  throw Error("MuJoCo error: " + text);
}

void WarningHandler(const char* message) {
  warning_count.fetch_add(1, std::memory_order_relaxed);
  spdlog::warn("MuJoCo warning: {}", OneLine(message));
}

}  // namespace

void InstallMujocoHandlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    // make spdlog's registry now, not lazily inside the first handler call, which may come on
    // any thread (ThreadSanitizer cannot see libspdlog's own static-init guard)
    spdlog::default_logger_raw();
    mju_user_error = ErrorHandler;
    mju_user_warning = WarningHandler;
  });
}

bool MujocoHandlersInstalled() {
  return mju_user_error == ErrorHandler && mju_user_warning == WarningHandler;
}

long MujocoWarningCount() { return warning_count.load(std::memory_order_relaxed); }

}  // namespace pchekov
