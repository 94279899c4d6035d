// Parsing of user-supplied values, and reading and atomic writing of files.
#pragma once

#include <Eigen/Core>
#include <string>

namespace pchekov {

// Parses a list of numbers separated by commas and/or white space ("0.1, -0.5 0") into a
// vector. Throws pchekov::Error naming `what` and the offending token for an empty list, a token
// that is not a number, or a non-finite value.
Eigen::VectorXd ParseVector(const std::string& text, const std::string& what);

// Reads a whole file; throws pchekov::Error naming the path when it cannot.
std::string ReadFile(const std::string& path);

// Writes `content` to `path` through a temporary file in the same folder and a rename, so that
// readers see the old file or the new one, never a partial one. Throws pchekov::Error naming the
// path when it cannot be written.
void WriteFileAtomic(const std::string& path, const std::string& content);

}  // namespace pchekov
