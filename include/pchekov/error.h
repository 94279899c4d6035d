// Errors thrown by the pchekov library on misuse and bad input.
#pragma once

#include <stdexcept>
#include <string>

namespace pchekov {

// Thrown for bad input (a missing file, malformed values, a wrong size); the message names the
// function or field and the offending value. Expected outcomes are statuses, not exceptions.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// Thrown by a long call without a partial answer when its Termination (context.h) is reached.
class Stopped : public Error {
 public:
  explicit Stopped(const std::string& message) : Error(message) {}
};

}  // namespace pchekov
