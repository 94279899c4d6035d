// libFuzzer target: query files (QueriesFromJson) against the pole scene's robot. Parsed queries
// must be within the joint limits and survive a round trip.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_util.h"
#include "pchekov/queries.h"
#include "pchekov/robot.h"

namespace {
const pchekov::Robot& SceneRobot() {
  static const pchekov::Robot robot =
      pchekov::Robot::Load(std::string(PCHEKOV_SOURCE_DIR) + "/scenes/tabletop_pole.xml");
  return robot;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const pchekov::Robot& robot = SceneRobot();
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<pchekov::Query> queries;
  try {
    queries = pchekov::QueriesFromJson(text, robot, "fuzz_queries.json");
  } catch (const pchekov::Error& e) {
    pchekov::fuzz::CheckMessage(e, "fuzz_queries.json");
    return 0;
  }
  for (const pchekov::Query& q : queries) {
    if (q.start.size() != robot.dof() || q.goal.size() != robot.dof()) {
      pchekov::fuzz::Fail("a parsed query has the wrong size");
    }
    try {
      robot.CheckConfiguration(q.start, "start");
      robot.CheckConfiguration(q.goal, "goal");
    } catch (const pchekov::Error& e) {
      pchekov::fuzz::Fail(std::string("a parsed query is not a valid configuration: ") + e.what());
    }
  }
  const std::string once = pchekov::QueriesToJson(queries);
  try {
    if (pchekov::QueriesToJson(pchekov::QueriesFromJson(once, robot, "round trip")) != once) {
      pchekov::fuzz::Fail("queries round trip changed the text");
    }
  } catch (const pchekov::Error& e) {
    pchekov::fuzz::Fail(std::string("parsed queries do not parse back: ") + e.what());
  }
  return 0;
}
