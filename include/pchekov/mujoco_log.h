// One handler for MuJoCo's errors and warnings.
#pragma once

#include <string>

namespace pchekov {

// Installs pchekov's handlers as MuJoCo's mju_user_error and mju_user_warning, once per process
// (later calls do nothing; thread-safe). Robot::Load calls it, so every model the library uses is
// covered. Afterwards:
// - a MuJoCo error (mju_error: stack overflow, bad size, invalid model in a call...) throws
//   pchekov::Error("MuJoCo error: <message>") from the MuJoCo call instead of MuJoCo's default
//   handler, which prints and calls exit(1). The mjData the failing call worked on is left in an
//   unspecified state: reset it (mj_resetData) or discard it before using it again.
// - a MuJoCo warning (mju_warning: instability, contact buffer full, ...) is logged through
//   spdlog at warn level ("MuJoCo warning: <message>") instead of being printed to stdout.
//   Per-run warnings of the executor are also counted from mjData::warning into its statuses.
// A handler that someone else installed before the first call is replaced.
void InstallMujocoHandlers();

// True when pchekov's handlers are MuJoCo's current mju_user_error and mju_user_warning.
bool MujocoHandlersInstalled();

// The number of MuJoCo warnings the handler has logged since the process started.
long MujocoWarningCount();

}  // namespace pchekov
