// Executions as JSON files: what `pchekov execute` writes and `render`, `validate` and
// `summary` read.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "pchekov/evaluation.h"
#include "pchekov/executor.h"
#include "pchekov/robot.h"

namespace pchekov {

// The saved form of a batch (format version 1): the executions with where they came from and
// the paper's verdict on them. docs/file-formats.md documents every field.
struct ExecutionFile : ExecutionResult {
  int version = 1;
  std::string scene;
  std::string model_hash;     // Robot::model_hash() of the scene
  std::string plan;           // path of the plan file executed
  std::string planner;        // the plan's planner ("chekov" or "p-chekov")
  double chance = 0.1;        // Delta the rule below is applied with
  std::uint64_t seed = 0;     // batch seed
  bool stop_at_first_collision = false;
  bool contact_forces = false;  // contacts simulated (true) or only detected (false)
  std::string gains;          // where the LQR and Kalman gains came from: "plan" or "recomputed"
  CollisionRate continuous_collision_rate;
  CollisionRate discrete_collision_rate;
  bool satisfies_continuous = false;  // continuous rate <= 1.5 chance (the paper's rule)
  bool satisfies_discrete = false;
};

// The saved form of `result`, a batch of `robot`'s made with `settings`, of the plan file `plan`
// by `planner`, with the gains' source and the verdict of the paper's rule for `chance`.
ExecutionFile MakeExecutionFile(const Robot& robot, const ExecutionResult& result,
                                const ExecutionSettings& settings, double chance,
                                const std::string& plan, const std::string& planner,
                                const std::string& gains);

std::string ExecutionToJson(const ExecutionFile& execution);

// Parses ExecutionToJson's output. Throws pchekov::Error naming `source` and the field for
// malformed JSON, an unsupported version, a missing or mistyped field, or non-finite values.
ExecutionFile ExecutionFromJson(const std::string& text, const std::string& source);

// Throws pchekov::Error unless `execution` was made in `robot`'s scene (model hash).
void CheckExecutionMatches(const ExecutionFile& execution, const Robot& robot,
                           const std::string& source);

}  // namespace pchekov
