// Private: reading a CollisionRate from JSON, for execution files and experiment records.
#pragma once

#include <string>

#include "json_reader.h"
#include "pchekov/evaluation.h"

namespace pchekov {
namespace internal {

// The rate object `name` of `object` ({collisions, runs, rate, lower, upper}), checked for
// consistency: 0 <= collisions <= runs, runs >= min_runs, 0 <= lower <= rate <= upper <= 1
// (an experiment records a planner that executed nothing as 0 of 0).
CollisionRate RateFromJson(const JsonReader& r, const Json& object, const std::string& name,
                           const std::string& where, int min_runs = 1);

}  // namespace internal
}  // namespace pchekov
