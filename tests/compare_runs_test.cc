// tools/compare_runs.py: its figures over the cases two results folders share, against values
// computed by hand from small synthetic folders, and its refusals.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.h"

namespace pchekov {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// one planner's part of a record, with the fields compare_runs.py reads
json Planner(double seconds, double risk_seconds, int iterations, double rate, bool satisfied,
             double path_length) {
  return {{"planning_seconds", seconds}, {"risk_seconds", risk_seconds},
          {"iterations", iterations},    {"executed", true},
          {"continuous", {{"rate", rate}}}, {"satisfies_continuous", satisfied},
          {"path_length", path_length},  {"pchekov_status", satisfied ? "success" : "risk not met"},
          {"estimated_risk", rate}};
}

json Record(int index, const std::string& status, const json& chekov, const json& pchekov) {
  return {{"case", index},
          {"status", status},
          {"start", {0.1 * index, 0.0}},
          {"goal", {0.0, 0.1 * index}},
          {"chekov", chekov},
          {"pchekov", pchekov}};
}

std::string WriteFolder(const std::string& name, const std::vector<json>& records) {
  const std::string dir = "/tmp/pchekov_compare_runs_test_" + std::to_string(::getpid()) + "_" +
                          name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream out(dir + "/cases.jsonl");
  for (const json& r : records) out << r.dump() << "\n";
  return dir;
}

std::string Script() { return "python3 " + test::SourcePath("tools/compare_runs.py"); }

bool Has(const std::string& text, const std::string& needle) {
  return text.find(needle) != std::string::npos;
}

// the two columns of the table row that starts with `label` (columns are 2+ spaces apart)
std::vector<std::string> Columns(const std::string& out, const std::string& label) {
  std::istringstream lines(out);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind(label, 0) != 0) continue;
    std::vector<std::string> columns;
    std::string rest = line.substr(label.size());
    size_t begin = rest.find_first_not_of(' ');
    while (begin != std::string::npos) {
      size_t end = rest.find("  ", begin);
      columns.push_back(rest.substr(begin, end == std::string::npos ? end : end - begin));
      begin = end == std::string::npos ? end : rest.find_first_not_of(' ', end);
    }
    return columns;
  }
  return {};
}

using Pair = std::vector<std::string>;

class CompareRuns : public ::testing::Test {
 protected:
  void SetUp() override {
    const json filtered = json::object();
    // deterministic Chekov's outcomes, the same in both folders
    const json chekov[] = {Planner(0.1, 0, 0, 0.30, false, 3), Planner(0.3, 0, 0, 0.20, false, 5),
                           filtered, Planner(0.2, 0, 0, 0.40, false, 4)};
    // A: cases 0, 1, 3 evaluated, 2 filtered; p-Chekov satisfies 0 and 1
    a_ = WriteFolder("a", {Record(0, "done", chekov[0], Planner(1.0, 0.5, 1, 0.00, true, 4)),
                           Record(1, "done", chekov[1], Planner(3.0, 0.7, 3, 0.10, true, 5)),
                           Record(2, "filtered", filtered, filtered),
                           Record(3, "done", chekov[3], Planner(2.0, 0.6, 2, 0.20, false, 6))});
    // B: the same cases, p-Chekov satisfies 0 and 3, and a case 4 that A lacks
    b_ = WriteFolder("b", {Record(0, "done", chekov[0], Planner(4.0, 1.0, 2, 0.05, true, 3)),
                           Record(1, "done", chekov[1], Planner(4.0, 1.0, 2, 0.25, false, 5)),
                           Record(2, "filtered", filtered, filtered),
                           Record(3, "done", chekov[3], Planner(4.0, 1.0, 2, 0.10, true, 4)),
                           Record(4, "done", Planner(9.0, 0, 0, 0.90, false, 9),
                                  Planner(9.0, 9.0, 9, 0.90, false, 9))});
  }
  void TearDown() override {
    fs::remove_all(a_);
    fs::remove_all(b_);
  }
  std::string a_, b_;
};

TEST_F(CompareRuns, FiguresOverTheCommonCases) {
  const test::CommandResult r = test::RunCommand(Script() + " " + a_ + " " + b_);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(Has(r.out, "4 cases in common (0 to 3)")) << r.out;
  // B's case 4 is left out; A's medians are those of 0.1, 0.3, 0.2 and of 1, 3, 2
  EXPECT_EQ(Columns(r.out, "cases evaluated (filtered)"), (Pair{"3 (1)", "3 (1)"})) << r.out;
  EXPECT_EQ(Columns(r.out, "planning time, Chekov / p-Chekov (median, s)"),
            (Pair{"0.200 / 2.000", "0.200 / 4.000"}));
  EXPECT_EQ(Columns(r.out, "p-Chekov's risk estimation (median, s)"), (Pair{"0.600", "1.000"}));
  // means: iterations (1 + 3 + 2) / 3 and 2; collision rates (0 + 10 + 20) / 3 and
  // (5 + 25 + 10) / 3 percent
  EXPECT_EQ(Columns(r.out, "p-Chekov iterations (mean)"), (Pair{"2.00", "2.00"}));
  EXPECT_EQ(Columns(r.out, "overall collision rate, p-Chekov"), (Pair{"10.00%", "13.33%"}));
  // satisfied: 2 of 3 in each, at (0 + 10) / 2 and (5 + 10) / 2 percent
  EXPECT_EQ(Columns(r.out, "continuous-time chance constraint satisfied"),
            (Pair{"2 (66.67%)", "2 (66.67%)"}));
  EXPECT_EQ(Columns(r.out, "satisfied cases: mean collision rate"), (Pair{"5.00%", "7.50%"}));
  // path lengths: (4 + 5 + 6) / (3 + 5 + 4) and (3 + 5 + 4) / 12
  EXPECT_EQ(Columns(r.out, "path length, p-Chekov / Chekov"), (Pair{"1.25", "1.00"}));
  // case 1 is satisfied only in A, case 3 only in B
  EXPECT_TRUE(Has(r.out, "differs: 2 (satisfied only in " + a_ + ": 1, only in " + b_ + ": 1)"))
      << r.out;
  EXPECT_TRUE(Has(r.out, "case 1: success, rate 0.10")) << r.out;
  EXPECT_TRUE(Has(r.out, "case 3: risk not met, rate 0.20")) << r.out;
  EXPECT_FALSE(Has(r.out, "case 0:")) << r.out;

  const test::CommandResult first = test::RunCommand(Script() + " --cases 2 " + a_ + " " + b_);
  ASSERT_EQ(first.status, 0) << first.err;
  EXPECT_TRUE(Has(first.out, "2 cases in common (0 to 1)")) << first.out;
  EXPECT_TRUE(Has(first.out, "differs: 1 (satisfied only in " + a_ + ": 1, only in")) << first.out;
}

TEST_F(CompareRuns, RefusesOtherStartsAndMissingFolders) {
  std::ifstream in(b_ + "/cases.jsonl");
  std::vector<json> records;
  for (std::string line; std::getline(in, line);) records.push_back(json::parse(line));
  records[0]["start"] = {9.0, 9.0};
  const std::string other = WriteFolder("other", records);
  const test::CommandResult r = test::RunCommand(Script() + " " + a_ + " " + other);
  EXPECT_EQ(r.status, 1);
  EXPECT_TRUE(Has(r.err, "case 0 has another start or goal")) << r.err;
  fs::remove_all(other);

  const test::CommandResult missing = test::RunCommand(Script() + " " + a_ + " " + a_ + "_none");
  EXPECT_EQ(missing.status, 1);
  EXPECT_TRUE(Has(missing.err, "cannot read " + a_ + "_none/cases.jsonl")) << missing.err;
}


// --same-records: equal but for the *_seconds fields passes; any other field fails, named
TEST_F(CompareRuns, SameRecordsIgnoresOnlyTimes) {
  std::ifstream in(a_ + "/cases.jsonl");
  std::vector<json> records;
  for (std::string line; std::getline(in, line);) records.push_back(json::parse(line));
  std::vector<json> retimed = records;
  retimed[0]["pchekov"]["planning_seconds"] = 7.5;
  retimed[3]["chekov"]["risk_seconds"] = 0.25;
  const std::string same = WriteFolder("retimed", retimed);
  const test::CommandResult r = test::RunCommand(Script() + " --same-records " + a_ + " " + same);
  EXPECT_EQ(r.status, 0) << r.out << r.err;
  EXPECT_TRUE(Has(r.out, "records equal but for their times: 4 of 4")) << r.out;

  retimed[1]["pchekov"]["estimated_risk"] = 0.5;
  retimed[3]["pchekov"]["path_length"] = 6.5;
  const std::string other = WriteFolder("changed", retimed);
  const test::CommandResult changed =
      test::RunCommand(Script() + " --same-records " + a_ + " " + other);
  EXPECT_EQ(changed.status, 1);
  EXPECT_TRUE(Has(changed.out, "records equal but for their times: 2 of 4")) << changed.out;
  EXPECT_TRUE(Has(changed.out, "case 1 differs in pchekov.estimated_risk")) << changed.out;
  EXPECT_TRUE(Has(changed.out, "case 3 differs in pchekov.path_length")) << changed.out;
  fs::remove_all(same);
  fs::remove_all(other);
}

// --ignore leaves a field out at any depth, and is refused without --same-records
TEST_F(CompareRuns, SameRecordsIgnoresTheNamedFields) {
  std::ifstream in(a_ + "/cases.jsonl");
  std::vector<json> records;
  for (std::string line; std::getline(in, line);) records.push_back(json::parse(line));
  records[0]["pchekov"]["motion_risk"] = {{"estimate", 0.01}};
  records[3]["chekov"]["motion_risk"] = {{"estimate", 0.2}};
  const std::string reported = WriteFolder("reported", records);
  const std::string plain = Script() + " --same-records " + a_ + " " + reported;
  const test::CommandResult without = test::RunCommand(plain);
  EXPECT_EQ(without.status, 1);
  EXPECT_TRUE(Has(without.out, "case 0 differs in pchekov.motion_risk")) << without.out;
  const test::CommandResult r = test::RunCommand(plain + " --ignore motion_risk");
  EXPECT_EQ(r.status, 0) << r.out << r.err;
  EXPECT_TRUE(Has(r.out, "records equal but for their times, motion_risk: 4 of 4")) << r.out;
  records[1]["pchekov"]["path_length"] = 6.5;
  const std::string other = WriteFolder("reported_other", records);
  const test::CommandResult changed = test::RunCommand(
      Script() + " --same-records --ignore motion_risk " + a_ + " " + other);
  EXPECT_EQ(changed.status, 1);
  EXPECT_TRUE(Has(changed.out, "case 1 differs in pchekov.path_length")) << changed.out;
  const test::CommandResult alone =
      test::RunCommand(Script() + " --ignore motion_risk " + a_ + " " + reported);
  EXPECT_EQ(alone.status, 1);
  EXPECT_TRUE(Has(alone.err, "--ignore needs --same-records")) << alone.err;
  fs::remove_all(reported);
  fs::remove_all(other);
}

}  // namespace
}  // namespace pchekov
