// libFuzzer target: joint-vector strings (ParseVector, used for --start, --goal, --q, ...).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_util.h"
#include "pchekov/io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  Eigen::VectorXd v;
  try {
    v = pchekov::ParseVector(text, "--start");
  } catch (const pchekov::Error& e) {
    pchekov::fuzz::CheckMessage(e, "--start");
    return 0;
  }
  if (v.size() == 0) pchekov::fuzz::Fail("ParseVector returned an empty vector");
  for (int i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) pchekov::fuzz::Fail("ParseVector returned a non-finite value");
  }
  // printed back at full precision, the values parse to the same vector
  std::string printed;
  char buf[40];
  for (int i = 0; i < v.size(); ++i) {
    std::snprintf(buf, sizeof(buf), "%.17g ", v[i]);
    printed += buf;
  }
  if (pchekov::ParseVector(printed, "again") != v) pchekov::fuzz::Fail("vector round trip");
  return 0;
}
