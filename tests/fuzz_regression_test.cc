// Inputs found by fuzzing the parsers (tools/fuzz.sh), kept as regression cases, and the
// committed seed corpora of tests/fuzz/corpus, which must stay valid inputs.
#include <dirent.h>

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "pchekov/error.h"
#include "pchekov/execution_io.h"
#include "pchekov/io.h"
#include "pchekov/plan_io.h"
#include "pchekov/queries.h"
#include "pchekov/robot.h"
#include "test_util.h"

namespace pchekov {
namespace {

std::vector<std::string> CorpusFiles(const std::string& name) {
  const std::string dir = test::SourcePath("tests/fuzz/corpus/" + name);
  std::vector<std::string> out;
  if (DIR* d = ::opendir(dir.c_str())) {
    while (dirent* e = ::readdir(d)) {
      if (e->d_name[0] != '.') out.push_back(dir + "/" + e->d_name);
    }
    ::closedir(d);
  }
  return out;
}

std::string Read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

const Robot& PoleRobot() {
  static const Robot robot = Robot::Load(test::SourcePath("scenes/tabletop_pole.xml"));
  return robot;
}

template <typename F>
std::string ErrorOf(F f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(FuzzCorpus, SeedPlansAndExecutionsParseAndRoundTrip) {
  const std::vector<std::string> plans = CorpusFiles("plan_json");
  ASSERT_GE(plans.size(), 3u);
  for (const std::string& f : plans) {
    const PlanFile plan = PlanFromJson(Read(f), f);
    const std::string once = PlanToJson(plan);
    EXPECT_EQ(PlanToJson(PlanFromJson(once, f)), once) << f;
  }
  const std::vector<std::string> execs = CorpusFiles("execution_json");
  ASSERT_GE(execs.size(), 2u);
  for (const std::string& f : execs) {
    const ExecutionFile e = ExecutionFromJson(Read(f), f);
    EXPECT_GE(e.runs.size(), 1u) << f;
    EXPECT_EQ(static_cast<int>(e.runs.size()), e.continuous_collision_rate.runs) << f;
    const std::string once = ExecutionToJson(e);
    EXPECT_EQ(ExecutionToJson(ExecutionFromJson(once, f)), once) << f;
  }
}

TEST(FuzzCorpus, SeedQueriesAndVectorsParse) {
  const std::vector<std::string> queries = CorpusFiles("queries");
  ASSERT_GE(queries.size(), 2u);
  for (const std::string& f : queries) {
    EXPECT_NO_THROW(QueriesFromJson(Read(f), PoleRobot(), f)) << f;
  }
  int parsed = 0;
  for (const std::string& f : CorpusFiles("vector")) {
    try {
      parsed += ParseVector(Read(f), "--q").size() > 0;
    } catch (const Error&) {
    }
  }
  EXPECT_GE(parsed, 4);
}


// found writing queries_fuzz (its round-trip property): a query file without end-effector
// positions was written back with
// "start_ee": [null, null, null] (NaN), which then failed to read ("start_ee[0] is not a
// number"); the experiment writes its cases this way and reads them back on resume
TEST(FuzzRegression, QueriesWithoutEndEffectorPositionsRoundTrip) {
  const std::string home = "[0, -0.55, 0, 0.75, 0, 1.26, 0]";
  const std::string text = "[{\"start\": " + home + ", \"goal\": " + home + "}]";
  const std::vector<Query> queries = QueriesFromJson(text, PoleRobot(), "q.json");
  ASSERT_EQ(queries.size(), 1u);
  EXPECT_FALSE(queries[0].start_ee.allFinite());
  const std::string written = QueriesToJson(queries);
  EXPECT_EQ(written.find("null"), std::string::npos) << written;
  const std::vector<Query> back = QueriesFromJson(written, PoleRobot(), "written.json");
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].start, queries[0].start);
  EXPECT_EQ(QueriesToJson(back), written);
}

// found writing vector_fuzz: a vertical tab or form feed between values gave
// "--q: '' is not a number"
TEST(FuzzRegression, AnyWhiteSpaceSeparatesVectorValues) {
  const Eigen::VectorXd v = ParseVector("1\v2\f3", "--q");
  ASSERT_EQ(v.size(), 3);
  EXPECT_EQ(v[2], 3);
  EXPECT_EQ(ErrorOf([] { ParseVector("\v", "--q"); }), "--q: no values given");
}

// found by CI's vector_fuzz run (its round-trip property): "0x1p-1050" parsed to an exact
// subnormal, but its 17-digit decimal form underflows in strtod (ERANGE) and was refused as "not
// a finite number"; underflow is a value (subnormal or zero), only overflow is an error
TEST(FuzzRegression, UnderflowingValuesParseAndRoundTrip) {
  const Eigen::VectorXd exact = ParseVector("1e0 39 0x1p-1050 .4", "--q");
  ASSERT_EQ(exact.size(), 4);
  EXPECT_EQ(exact[2], std::ldexp(1.0, -1050));
  EXPECT_EQ(ParseVector("1 39 8.289046058458095e-317 0.40000000000000002", "--q"), exact);
  EXPECT_EQ(ParseVector("1e-400,-1e-400", "--q"), Eigen::VectorXd::Zero(2));
  EXPECT_EQ(ErrorOf([] { ParseVector("1e400", "--q"); }), "--q: '1e400' is not a finite number");
}

// a committed seed, edited: the first field of `edit` replaced (the rest of the seed stays valid)
std::string EditedSeed(const std::string& seed, void (*edit)(nlohmann::json&)) {
  nlohmann::json j = nlohmann::json::parse(Read(test::SourcePath("tests/fuzz/corpus/" + seed)));
  edit(j);
  return j.dump();
}
const char* const kPlanSeed = "plan_json/pchekov_3_waypoints.json";

// found reading PlanFromJson against plan_json_fuzz's rules (a message names the file, on one
// line): an unknown estimator or mode gave RiskEstimatorFromString's message, which named neither
// the file nor the field and quoted the value raw (a "\n" in it split the message)
TEST(FuzzRegression, UnknownRiskEstimatorOrModeNamesTheFileAndFieldOnOneLine) {
  const std::string estimator = EditedSeed(kPlanSeed, [](nlohmann::json& j) {
    j["risk_settings"]["estimator"] = "g\nh";
  });
  EXPECT_EQ(ErrorOf([&] { PlanFromJson(estimator, "p.json"); }),
            "p.json: field 'risk_settings.estimator' is \"g\\nh\", not gh, mc or qmc");
  const std::string mode =
      EditedSeed(kPlanSeed, [](nlohmann::json& j) { j["risk_settings"]["mode"] = "both"; });
  EXPECT_EQ(ErrorOf([&] { PlanFromJson(mode, "p.json"); }),
            "p.json: field 'risk_settings.mode' is \"both\", not discrete or continuous");
}

// found reading PlanFromJson for plan_json_fuzz (UBSan would stop on it): risk_settings.seed was
// read as a double and cast, undefined for a negative seed or one beyond 2^64, and rounded
// beyond 2^53
TEST(FuzzRegression, RiskSeedIsAnExactNonNegativeInteger) {
  const std::string negative =
      EditedSeed(kPlanSeed, [](nlohmann::json& j) { j["risk_settings"]["seed"] = -1; });
  EXPECT_EQ(ErrorOf([&] { PlanFromJson(negative, "p.json"); }),
            "p.json: field 'risk_settings.seed' is not a non-negative integer");
  const std::string fraction =
      EditedSeed(kPlanSeed, [](nlohmann::json& j) { j["risk_settings"]["seed"] = 1e30; });
  EXPECT_EQ(ErrorOf([&] { PlanFromJson(fraction, "p.json"); }),
            "p.json: field 'risk_settings.seed' is not a non-negative integer");
  const std::string largest = EditedSeed(kPlanSeed, [](nlohmann::json& j) {
    j["risk_settings"]["seed"] = std::uint64_t{18446744073709551615u};
  });
  const PlanFile plan = PlanFromJson(largest, "p.json");
  EXPECT_EQ(plan.risk_settings.seed, std::uint64_t{18446744073709551615u});
  EXPECT_EQ(PlanToJson(PlanFromJson(PlanToJson(plan), "again")), PlanToJson(plan));
}

// found reading PlanFromJson for the fuzzer's round trip: clearance at some waypoints only was
// kept as a shorter list and written back at the first waypoints, under the wrong ones
TEST(FuzzRegression, ClearanceAtSomeWaypointsOnlyIsRefused) {
  const std::string text =
      EditedSeed(kPlanSeed, [](nlohmann::json& j) { j["waypoints"][0].erase("clearance"); });
  EXPECT_EQ(ErrorOf([&] { PlanFromJson(text, "p.json"); }),
            "p.json: 'clearance' must be given at every waypoint or at none");
}

// found reading QueriesFromJson for queries_fuzz: a near_limit that is not a boolean was
// silently read as false
TEST(FuzzRegression, QueryNearLimitMustBeABoolean) {
  const std::string home = "[0, -0.55, 0, 0.75, 0, 1.26, 0]";
  const std::string text =
      "[{\"start\": " + home + ", \"goal\": " + home + ", \"near_limit\": 1}]";
  EXPECT_EQ(ErrorOf([&] { QueriesFromJson(text, PoleRobot(), "q.json"); }),
            "q.json: query 0: field 'near_limit' is not a boolean");
}

// found reading ExecutionFromJson for execution_json_fuzz: a colliding waypoint index beyond
// int's range wrapped (4294967304 read as 8)
TEST(FuzzRegression, CollidingWaypointBeyondIntIsRefused) {
  const std::string text = EditedSeed("execution_json/chekov_2_runs.json", [](nlohmann::json& j) {
    j["runs"][0]["colliding_waypoints"][0] = std::int64_t{4294967304};
  });
  EXPECT_EQ(ErrorOf([&] { ExecutionFromJson(text, "e.json"); }),
            "e.json: field 'runs[0].colliding_waypoints' must hold waypoint indices (integers "
            "from 0 to 2147483647)");
}

}  // namespace
}  // namespace pchekov
