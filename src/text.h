// Private: the one way the library writes numbers into messages and files (fmt, which spdlog
// brings). Messages are one fmt::format each (#include <spdlog/fmt/fmt.h>):
//   throw Error(fmt::format("Execute: runs = {} must be >= 1", settings.runs));
// integers and strings with {} (as std::to_string), doubles with {:g} (6 significant digits, as
// printf's %g), or a fixed precision such as {:.4f} where a table or a record wants one. fmt 9
// aligns inf and nan left under a bare width: give numbers in columns an explicit '>' ({:>8.3f}).
#pragma once

#include <spdlog/fmt/fmt.h>

// (No helper of its own: fmt is the helper. Include this header for <spdlog/fmt/fmt.h>.)
