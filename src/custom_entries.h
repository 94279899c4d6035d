// Private: reading the `pchekov:*` entries of an MJCF file's <custom> element (docs/scenes.md):
// the robot and scene declarations that Robot::Load and SampleQueries read.
#pragma once

#include <mujoco/mujoco.h>

#include <optional>
#include <string>
#include <vector>

namespace pchekov {
namespace internal {

// The data of <text name="`name`">, or nothing when the model has no such text.
std::optional<std::string> CustomText(const mjModel* m, const std::string& name);

// The data of <numeric name="`name`">, or nothing when the model has no such numeric.
std::optional<std::vector<double>> CustomNumeric(const mjModel* m, const std::string& name);

// The names of the texts whose names start with `prefix` and end with `suffix`, with both cut
// off, in the order of the file ("pchekov:arm:", ":joints" gives the declared arms).
std::vector<std::string> CustomTextsBetween(const mjModel* m, const std::string& prefix,
                                            const std::string& suffix);

// The same for the numerics ("pchekov:obstacle:", ":yaw_std" gives the bodies declaring a yaw).
std::vector<std::string> CustomNumericsBetween(const mjModel* m, const std::string& prefix,
                                               const std::string& suffix);

// Whitespace-separated words of `text`.
std::vector<std::string> Words(const std::string& text);

}  // namespace internal
}  // namespace pchekov
