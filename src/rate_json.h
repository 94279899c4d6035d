// Private: collision rates and whole-motion risks in JSON, shared by plan and execution files
// and experiment records.
#pragma once

#include <string>

#include "json_reader.h"
#include "pchekov/evaluation.h"
#include "pchekov/risk.h"

namespace pchekov {
namespace internal {

// The rate object `name` of `object` ({collisions, runs, rate, lower, upper}), checked for
// consistency: 0 <= collisions <= runs, runs >= min_runs, 0 <= lower <= rate <= upper <= 1
// (an experiment records a planner that executed nothing as 0 of 0).
CollisionRate RateFromJson(const JsonReader& r, const Json& object, const std::string& name,
                           const std::string& where, int min_runs = 1);

// A whole-motion risk as {estimate, interval: [lower, upper], confidence, samples}, and back,
// checked: 0 <= lower <= estimate <= upper <= 1, samples >= 1, confidence in (0, 1).
Json MotionRiskJson(const MotionRisk& m);
MotionRisk MotionRiskFromJson(const JsonReader& r, const Json& object, const std::string& name,
                              const std::string& where);

}  // namespace internal
}  // namespace pchekov
