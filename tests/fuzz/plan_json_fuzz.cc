// libFuzzer target: plan JSON (PlanFromJson). A parsed plan must serialize and parse back to the
// same text.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_util.h"
#include "pchekov/plan_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  pchekov::PlanFile plan;
  try {
    plan = pchekov::PlanFromJson(text, "fuzz.json");
  } catch (const pchekov::Error& e) {
    pchekov::fuzz::CheckMessage(e, "fuzz.json");
    return 0;
  }
  const std::string once = pchekov::PlanToJson(plan);
  pchekov::PlanFile again;
  try {
    again = pchekov::PlanFromJson(once, "round trip");
  } catch (const pchekov::Error& e) {
    pchekov::fuzz::Fail(std::string("a parsed plan does not parse back: ") + e.what());
  }
  if (pchekov::PlanToJson(again) != once) pchekov::fuzz::Fail("plan round trip changed the text");
  return 0;
}
