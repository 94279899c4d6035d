// Private: the one way the library writes numbers into messages and files (fmt, which spdlog
// brings).
#pragma once

#include <spdlog/fmt/fmt.h>

#include <string>

namespace pchekov {
namespace internal {

// `v` with 6 significant digits, as printf's %g: "0.1", "1e-06", "inf".
inline std::string Num(double v) { return fmt::format("{:g}", v); }

// `v` with `digits` significant digits (%.*g).
inline std::string Num(double v, int digits) { return fmt::format("{:.{}g}", v, digits); }

}  // namespace internal
}  // namespace pchekov
