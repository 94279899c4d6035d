// libFuzzer target: execution JSON (ExecutionFromJson). A parsed execution must serialize and
// parse back to the same text.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_util.h"
#include "pchekov/execution_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  pchekov::ExecutionFile exec;
  try {
    exec = pchekov::ExecutionFromJson(text, "fuzz_exec.json");
  } catch (const pchekov::Error& e) {
    pchekov::fuzz::CheckMessage(e, "fuzz_exec.json");
    return 0;
  }
  const std::string once = pchekov::ExecutionToJson(exec);
  pchekov::ExecutionFile again;
  try {
    again = pchekov::ExecutionFromJson(once, "round trip");
  } catch (const pchekov::Error& e) {
    pchekov::fuzz::Fail(std::string("a parsed execution does not parse back: ") + e.what());
  }
  if (pchekov::ExecutionToJson(again) != once) {
    pchekov::fuzz::Fail("execution round trip changed the text");
  }
  return 0;
}
