// Shared by the libFuzzer targets in tests/fuzz: what a parser may do with arbitrary input.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

#include "pchekov/error.h"

namespace pchekov::fuzz {

// A parser either succeeds or throws pchekov::Error with a message naming the source; any other
// exception escapes to libFuzzer, which reports it as a crash. Messages must be one line.
// With PCHEKOV_FUZZ_VERBOSE set, prints the message (to see why a seed is refused).
inline void CheckMessage(const Error& e, const std::string& must_contain) {
  const std::string message = e.what();
  if (std::getenv("PCHEKOV_FUZZ_VERBOSE")) std::fprintf(stderr, "refused: %s\n", message.c_str());
  if (message.find('\n') != std::string::npos) {
    std::fprintf(stderr, "error message spans lines: %s\n", message.c_str());
    std::abort();
  }
  if (message.find(must_contain) == std::string::npos) {
    std::fprintf(stderr, "error message does not name '%s': %s\n", must_contain.c_str(),
                 message.c_str());
    std::abort();
  }
}

// A property of a successfully parsed input that does not hold.
[[noreturn]] inline void Fail(const std::string& what) {
  std::fprintf(stderr, "fuzz property failed: %s\n", what.c_str());
  std::abort();
}

}  // namespace pchekov::fuzz
