// Inputs found by fuzzing the parsers (tools/fuzz.sh), kept as regression cases, and the
// committed seed corpora of tests/fuzz/corpus, which must stay valid inputs.
#include <dirent.h>

#include <gtest/gtest.h>

#include <fstream>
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

}  // namespace
}  // namespace pchekov
