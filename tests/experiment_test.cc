// pchekov experiment: the smoke preset end to end (output structure, summary, resume, growth to
// more cases, refusal of another configuration, p-Chekov against Chekov) and an mpirun -np 2
// run equal to one process.
#include "pchekov/experiment.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "pchekov/error.h"
#include "pchekov/io.h"
#include "test_util.h"

namespace pchekov {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using Result = test::CommandResult;

Result Shell(const std::string& command) { return test::RunCommand(command); }

std::vector<std::string> Lines(const std::string& path) {
  std::vector<std::string> lines;
  std::istringstream in(ReadFile(path));
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) lines.push_back(line);
  }
  return lines;
}

// drops every "..._seconds" / "seconds" field (wall-clock times differ between runs)
json WithoutTimes(json j) {
  if (j.is_object()) {
    json out = json::object();
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string& k = it.key();
      if (k == "seconds" || (k.size() > 8 && k.compare(k.size() - 8, 8, "_seconds") == 0)) continue;
      out[k] = WithoutTimes(it.value());
    }
    return out;
  }
  return j;
}

// the records of a folder by case index, without times
std::map<int, json> Records(const std::string& dir) {
  std::map<int, json> records;
  for (const std::string& line : Lines(dir + "/cases.jsonl")) {
    const json j = json::parse(line);
    records[j.at("case").get<int>()] = WithoutTimes(j);
  }
  return records;
}

constexpr int kCases = 5;
constexpr int kRuns = 20;

// the smoke preset, smaller: 5 cases, 20 runs, QMC with 128 samples, the tests' roadmap;
// no time limit, so that two runs plan alike however slow the machine (under the sanitizers a
// TrajOpt solve could hit its 5 s in one run and not in the other)
std::string Args(const std::string& out, int threads, const std::string& extra = "",
                 int cases = kCases) {
  return std::string(" experiment --scene pole --preset smoke --no-time-limit --cases ") +
         std::to_string(cases) + " --runs " + std::to_string(kRuns) +
         " --roadmap-nodes 300 --cache-dir " +
         "/tmp/pchekov_test_cache --threads " + std::to_string(threads) + " --out " + out + " " +
         extra;
}

class ExperimentSmoke : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = "/tmp/pchekov_experiment_test_" + std::to_string(::getpid());
    fs::remove_all(root_);
    fs::create_directories(root_);
    smoke_ = root_ + "/smoke";
    first_ = Shell(std::string(PCHEKOV_CLI_PATH) + Args(smoke_, 2));
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }

  static std::string root_, smoke_;
  static Result first_;
};
std::string ExperimentSmoke::root_, ExperimentSmoke::smoke_;
Result ExperimentSmoke::first_;

TEST_F(ExperimentSmoke, WritesRecordsSummaryAndPlots) {
  ASSERT_EQ(first_.status, 0) << first_.err;
  for (const char* name : {"config.json", "queries.json", "cases.jsonl", "summary.json",
                           "summary.md"}) {
    EXPECT_TRUE(fs::exists(smoke_ + "/" + name)) << name;
  }
  for (const char* name : {"planning_time.png", "collision_rates.png", "calibration.png",
                           "breakdown.png"}) {
    const std::string png = ReadFile(smoke_ + "/" + name);
    ASSERT_GT(png.size(), 1000u) << name;
    EXPECT_EQ(png.substr(1, 3), "PNG") << name;
  }
  // no temporary files left behind
  for (const auto& entry : fs::directory_iterator(smoke_)) {
    EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos) << entry.path();
    EXPECT_NE(entry.path().filename().string().rfind(".plots", 0), 0u) << entry.path();
  }
  // the preset's settings, as recorded
  const json config = json::parse(ReadFile(smoke_ + "/config.json"));
  EXPECT_EQ(config.at("runs"), 20);
  EXPECT_EQ(config.at("risk").at("samples"), 128);
  EXPECT_EQ(config.at("risk").at("nodes"), 2);
  const std::map<int, json> records = Records(smoke_);
  ASSERT_EQ(records.size(), static_cast<size_t>(kCases));
  EXPECT_EQ(records.begin()->first, 0);
  EXPECT_EQ(records.rbegin()->first, kCases - 1);
  int filtered = 0, done = 0;
  for (const auto& [index, r] : records) {
    const std::string status = r.at("status");
    filtered += status == "filtered";
    done += status == "done";
    EXPECT_NE(status, "error") << r.dump();
    EXPECT_TRUE(r.at("chekov").at("ran").get<bool>());
    if (status != "done") continue;
    for (const char* planner : {"chekov", "pchekov"}) {
      const json& o = r.at(planner);
      if (!o.at("executed").get<bool>()) continue;
      EXPECT_EQ(o.at("continuous").at("runs").get<int>(), kRuns);
      EXPECT_GE(o.at("continuous").at("collisions").get<int>(),
                o.at("discrete").at("collisions").get<int>())
          << "discrete contacts are contacts too";
      const bool sat = o.at("continuous").at("collisions").get<int>() <= 0.15 * kRuns + 1e-9;
      EXPECT_EQ(o.at("satisfies_continuous").get<bool>(), sat);
      EXPECT_GT(o.at("path_length").get<double>(), 0);
    }
    EXPECT_LE(r.at("start_risk").get<double>(), 0.15);
    EXPECT_LE(r.at("goal_risk").get<double>(), 0.15);
  }
  EXPECT_GE(done, kCases / 2) << "most cases should be evaluated";

  const json s = json::parse(ReadFile(smoke_ + "/summary.json"));
  EXPECT_EQ(s.at("scene_name"), "Tabletop with a Pole");
  EXPECT_EQ(s.at("cases").at("configured").get<int>(), kCases);
  EXPECT_EQ(s.at("cases").at("finished").get<int>(), kCases);
  EXPECT_EQ(s.at("cases").at("filtered").get<int>(), filtered);
  EXPECT_EQ(s.at("cases").at("evaluated").get<int>(), done);
  EXPECT_EQ(s.at("runs").get<int>(), kRuns);
  const json& table = s.at("table");
  ASSERT_EQ(table.size(), 20u);
  EXPECT_EQ(table[0].at("subject"), "deterministic Chekov");
  EXPECT_DOUBLE_EQ(table[0].at("paper").get<double>(), 1.10);   // the paper's pole column
  EXPECT_DOUBLE_EQ(table[6].at("paper").get<double>(), 0.876);
  EXPECT_DOUBLE_EQ(table[19].at("paper").get<double>(), -0.39);
  // the overall collision rate is the mean of the per-case rates
  double sum = 0;
  int n = 0;
  for (const auto& [index, r] : records) {
    if (r.at("status") == "done" && r.at("pchekov").at("executed").get<bool>()) {
      sum += r.at("pchekov").at("continuous").at("rate").get<double>();
      ++n;
    }
  }
  ASSERT_GT(n, 0);
  EXPECT_NEAR(table[3].at("value").get<double>(), sum / n, 1e-12);
  double parts = 0;
  for (const auto& [name, v] : s.at("breakdown").items()) parts += v.get<double>();
  EXPECT_NEAR(parts, 1.0, 1e-12);
  const std::string md = ReadFile(smoke_ + "/summary.md");
  EXPECT_NE(md.find("| Planning Time (s) | deterministic Chekov |"), std::string::npos) << md;
  EXPECT_NE(md.find("87.60%"), std::string::npos) << md;
  EXPECT_NE(md.find("satisfied after iterations"), std::string::npos) << md;
  // the figures written are listed
  EXPECT_EQ(s.at("plots"), json({"planning_time.png", "collision_rates.png", "calibration.png",
                                 "breakdown.png"}));
  EXPECT_NE(md.find("Plots: planning_time.png, collision_rates.png"), std::string::npos) << md;
}

// with an initial hit-in distance, p-Chekov's first plan is not deterministic Chekov's: the
// summary records the distance and says what the breakdown's first row then counts
TEST(ExperimentSummary, SaysWhatTheFirstPlanWasWithAnInitialHitIn) {
  ExperimentSettings settings;
  settings.pchekov.initial_hit_in = 0;  // the paper's first plan
  const std::string paper = "so it is deterministic Chekov's";
  const std::string hit_in = "an initial hit-in distance of 0.04 m at every waypoint";
  ExperimentSummary s = Summarize({}, settings, PaperScenario::kPole, "Tabletop with a Pole");
  EXPECT_EQ(json::parse(SummaryToJson(s)).at("initial_hit_in"), 0.0);
  EXPECT_NE(SummaryToMarkdown(s).find(paper), std::string::npos);
  EXPECT_EQ(SummaryToMarkdown(s).find(hit_in), std::string::npos);
  settings.pchekov.initial_hit_in = 0.04;
  s = Summarize({}, settings, PaperScenario::kPole, "Tabletop with a Pole");
  EXPECT_EQ(json::parse(SummaryToJson(s)).at("initial_hit_in"), 0.04);
  EXPECT_NE(SummaryToMarkdown(s).find(hit_in), std::string::npos) << SummaryToMarkdown(s);
  EXPECT_EQ(SummaryToMarkdown(s).find(paper), std::string::npos);
}

// the calibration table bins each planner's executed plans by estimate, with the mean estimate,
// the mean measured rate and the plans whose measured interval lies above their estimate
TEST(ExperimentSummary, CalibrationBinsPlansByTheirEstimate) {
  auto outcome = [](double estimate, int collisions, bool executed = true) {
    PlannerOutcome o;
    o.ran = o.executed = executed;
    o.estimated_risk = estimate;
    o.continuous = o.discrete = ClopperPearson(collisions, 100);
    return o;
  };
  std::vector<CaseRecord> records(4);
  for (CaseRecord& r : records) r.status = CaseStatus::kDone;
  records[0].chekov = outcome(0, 0), records[0].pchekov = outcome(0, 2);
  records[1].chekov = outcome(0.005, 3), records[1].pchekov = outcome(0.05, 5);
  records[2].chekov = outcome(2.0, 40), records[2].pchekov = outcome(0.05, 20);
  records[3].chekov = outcome(0.5, 0, false), records[3].pchekov = outcome(0.5, 0, false);
  records.push_back(records[2]);
  records.back().status = CaseStatus::kFiltered;  // not evaluated: not binned
  const ExperimentSummary s = Summarize(records, ExperimentSettings(), PaperScenario::kPole, "t");
  ASSERT_EQ(s.calibration.size(), 14u);  // 7 bins per planner
  auto bin = [&](int planner, int b) { return s.calibration[7 * planner + b]; };
  // Chekov: one plan at exactly 0, one in (0, 0.01], one above 1 whose interval is below 2
  EXPECT_EQ(bin(0, 0).plans, 1);
  EXPECT_EQ(bin(0, 0).high, 0);
  EXPECT_EQ(bin(0, 1).plans, 1);
  EXPECT_DOUBLE_EQ(bin(0, 1).mean_rate, 0.03);
  EXPECT_EQ(bin(0, 1).above, 1);  // 3 of 100: the interval's lower end is above 0.005
  EXPECT_EQ(bin(0, 6).plans, 1);
  EXPECT_TRUE(std::isinf(bin(0, 6).high));
  EXPECT_DOUBLE_EQ(bin(0, 6).mean_estimate, 2.0);
  EXPECT_EQ(bin(0, 6).above, 0);
  EXPECT_EQ(bin(0, 5).plans, 0);  // the unexecuted 0.5
  EXPECT_TRUE(std::isnan(bin(0, 5).mean_estimate));
  // p-Chekov: 2 of 100 at an estimate of 0, and two plans at 0.05 of which 20 of 100 is above
  EXPECT_EQ(bin(1, 0).plans, 1);
  EXPECT_EQ(bin(1, 0).above, 1);
  EXPECT_EQ(bin(1, 3).plans, 2);
  EXPECT_DOUBLE_EQ(bin(1, 3).low, 0.03);
  EXPECT_DOUBLE_EQ(bin(1, 3).high, 0.1);
  EXPECT_DOUBLE_EQ(bin(1, 3).mean_estimate, 0.05);
  EXPECT_DOUBLE_EQ(bin(1, 3).mean_rate, 0.125);
  EXPECT_EQ(bin(1, 3).above, 1);
  int plans = 0;
  for (const CalibrationBin& b : s.calibration) plans += b.plans;
  EXPECT_EQ(plans, 6);
  const std::string md = SummaryToMarkdown(s);
  EXPECT_NE(md.find("| p-Chekov | (0.03, 0.1] | 2 | 0.0500 | 0.1250 | 1 |"), std::string::npos)
      << md;
  EXPECT_NE(md.find("| deterministic Chekov | > 1 | 1 | 2.0000 | 0.4000 | 0 |"), std::string::npos)
      << md;
  EXPECT_EQ(md.find("| (0.3, 1] |"), std::string::npos) << "empty bins are left out";
  const json j = json::parse(SummaryToJson(s)).at("calibration");
  ASSERT_EQ(j.size(), 14u);
  EXPECT_TRUE(j[6].at("high").is_null());
  EXPECT_EQ(j[10].at("measured_interval_above_estimate"), 1);
}

// the whole-motion check counts, per planner, the executed plans with a whole-motion estimate
// whose interval overlaps the measured rate's, and those whose union sum is below it
TEST(ExperimentSummary, ChecksWholeMotionRisksAgainstMeasuredRates) {
  auto outcome = [](double union_sum, double estimate, double lower, double upper,
                    int collisions) {
    PlannerOutcome o;
    o.ran = o.executed = true;
    o.estimated_risk = union_sum;
    o.motion_risk = {estimate, lower, upper, 0.95, 1024};
    o.continuous = o.discrete = ClopperPearson(collisions, 100);
    return o;
  };
  std::vector<CaseRecord> records(3);
  for (CaseRecord& r : records) r.status = CaseStatus::kDone;
  // 10 of 100 measures about [0.049, 0.176]: [0.08, 0.12] overlaps it, [0.2, 0.3] does not
  records[0].chekov = outcome(0.3, 0.1, 0.08, 0.12, 10);
  records[1].chekov = outcome(0.2, 0.25, 0.2, 0.3, 10);  // union sum below the estimate
  records[2].chekov = outcome(0.5, 0.4, 0.3, 0.5, 0);
  records[2].chekov.executed = false;  // not counted
  for (CaseRecord& r : records) r.pchekov = outcome(0.01, 0, 0, 0.004, 0);
  records[2].pchekov.motion_risk = {};  // not estimated: not counted
  ExperimentSummary s = Summarize(records, ExperimentSettings(), PaperScenario::kPole, "t");
  ASSERT_EQ(s.motion_risk.size(), 2u);
  EXPECT_EQ(s.motion_risk[0].plans, 2);
  EXPECT_EQ(s.motion_risk[0].overlapping, 1);
  EXPECT_EQ(s.motion_risk[0].union_below, 1);
  EXPECT_EQ(s.motion_risk[0].union_below_interval, 0);  // 0.2 is the interval's lower end
  EXPECT_DOUBLE_EQ(s.motion_risk[0].mean_estimate, 0.175);
  EXPECT_DOUBLE_EQ(s.motion_risk[0].mean_rate, 0.1);
  EXPECT_EQ(s.motion_risk[1].plans, 2);
  EXPECT_EQ(s.motion_risk[1].overlapping, 2);  // 0 of 100 against [0, 0.004]
  EXPECT_EQ(s.motion_risk[1].union_below, 0);
  const std::string md = SummaryToMarkdown(s);
  EXPECT_NE(md.find("| deterministic Chekov | 2 | 1 | 1 | 0 | 0.1750 | 0.1000 |"),
            std::string::npos)
      << md;
  EXPECT_EQ(json::parse(SummaryToJson(s)).at("motion_risk").at(1).at("intervals_overlapping"), 2);
  // records without whole-motion risks: neither the table nor the JSON field
  for (CaseRecord& r : records) r.chekov.motion_risk = r.pchekov.motion_risk = {};
  s = Summarize(records, ExperimentSettings(), PaperScenario::kPole, "t");
  EXPECT_TRUE(s.motion_risk.empty());
  EXPECT_EQ(SummaryToMarkdown(s).find("Whole-motion"), std::string::npos);
  EXPECT_FALSE(json::parse(SummaryToJson(s)).contains("motion_risk"));
}

// a record keeps its whole-motion risks, and one without them has no such field
TEST(ExperimentRecord, KeepsWholeMotionRisksOnlyWhereEstimated) {
  CaseRecord r;
  r.status = CaseStatus::kDone;
  r.start = r.goal = Eigen::VectorXd::Zero(2);
  r.pchekov.motion_risk = {0.0625, 0.03, 0.1, 0.95, 1024};
  const CaseRecord back = CaseRecordFromJson(CaseRecordToJson(r), "record");
  EXPECT_EQ(back.pchekov.motion_risk.samples, 1024);
  EXPECT_DOUBLE_EQ(back.pchekov.motion_risk.estimate, 0.0625);
  EXPECT_DOUBLE_EQ(back.pchekov.motion_risk.lower, 0.03);
  EXPECT_DOUBLE_EQ(back.pchekov.motion_risk.upper, 0.1);
  EXPECT_EQ(back.chekov.motion_risk.samples, 0);
  const json j = json::parse(CaseRecordToJson(r));
  EXPECT_FALSE(j.at("chekov").contains("motion_risk"));
  json bad = j;
  bad["pchekov"]["motion_risk"]["interval"] = {0.2, 0.1};
  try {
    CaseRecordFromJson(bad.dump(), "record");
    ADD_FAILURE() << "an interval that does not hold its estimate was read";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("pchekov.motion_risk"), std::string::npos) << e.what();
  }
}

// a results folder given relative to the working directory: gnuplot runs in a temporary folder
// of it, so its paths must not be resolved against that folder
TEST_F(ExperimentSmoke, RelativeOutputFolderGetsItsPlots) {
  ASSERT_EQ(first_.status, 0) << first_.err;
  const std::string copy = root_ + "/relative";
  fs::copy(smoke_, copy, fs::copy_options::recursive);
  for (const char* name : {"planning_time.png", "collision_rates.png", "calibration.png",
                           "breakdown.png"}) {
    fs::remove(copy + "/" + name);
  }
  const Result r = Shell("cd " + root_ + " && " + PCHEKOV_CLI_PATH + Args("relative", 2));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("0 to run"), std::string::npos) << r.err;
  for (const char* name : {"planning_time.png", "collision_rates.png", "calibration.png",
                           "breakdown.png"}) {
    EXPECT_GT(fs::file_size(copy + "/" + name), 1000u) << name;
  }
}

// the table's row of `group` and `subject`, by name
double TableValue(const json& summary, const std::string& group, const std::string& subject) {
  std::string current;
  for (const json& row : summary.at("table")) {
    if (!row.at("group").get<std::string>().empty()) current = row.at("group");
    if (current == group && row.at("subject") == subject) return row.at("value").get<double>();
  }
  ADD_FAILURE() << "no row " << group << " / " << subject;
  return NAN;
}

// p-Chekov does what it is for on the smoke cases: deterministic Chekov collides, p-Chekov much
// less, and on at least one case p-Chekov's plan meets the chance constraint with no collision
// where Chekov's collides (a planner that returned Chekov's plans, or none, would fail here)
TEST_F(ExperimentSmoke, PChekovCollidesLessThanChekov) {
  ASSERT_EQ(first_.status, 0) << first_.err;
  const json s = json::parse(ReadFile(smoke_ + "/summary.json"));
  const double chekov = TableValue(s, "Overall Collision Rate", "deterministic Chekov");
  const double pchekov = TableValue(s, "Overall Collision Rate", "p-Chekov");
  EXPECT_GT(chekov, 0.2) << "the smoke cases should be hard for deterministic Chekov";
  EXPECT_LT(pchekov, 0.5 * chekov) << "p-Chekov " << pchekov << ", Chekov " << chekov;
  int rescued = 0;
  for (const auto& [index, record] : Records(smoke_)) {
    if (record.at("status") != "done") continue;
    const json& p = record.at("pchekov");
    const bool collision_free = p.at("continuous").at("collisions").get<int>() == 0;
    rescued += p.at("pchekov_status") == "success" && collision_free &&
               record.at("chekov").at("continuous").at("collisions").get<int>() > 0;
  }
  EXPECT_GE(rescued, 1);
}

TEST_F(ExperimentSmoke, ResumesWithoutRedoingFinishedCases) {
  ASSERT_EQ(first_.status, 0) << first_.err;
  const std::string dir = root_ + "/resume";
  fs::copy(smoke_, dir, fs::copy_options::recursive);
  // an interrupted run: the last record cut short mid-line
  std::vector<std::string> lines = Lines(dir + "/cases.jsonl");
  ASSERT_EQ(lines.size(), static_cast<size_t>(kCases));
  {
    std::ofstream out(dir + "/cases.jsonl", std::ios::trunc);
    for (int i = 0; i < kCases - 1; ++i) out << lines[i] << "\n";
    out << lines[kCases - 1].substr(0, lines[kCases - 1].size() / 2);
  }
  fs::remove(dir + "/summary.json");
  const Result r = Shell(std::string(PCHEKOV_CLI_PATH) + Args(dir, 2));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("dropping an incomplete last line"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("4 finished before, 1 to run"), std::string::npos) << r.err;
  const std::vector<std::string> after = Lines(dir + "/cases.jsonl");
  ASSERT_EQ(after.size(), static_cast<size_t>(kCases));
  // finished cases kept byte for byte (their times too: not redone)
  for (int i = 0; i < kCases - 1; ++i) EXPECT_EQ(after[i], lines[i]) << i;
  // the redone one equals the first run's up to wall-clock times
  EXPECT_EQ(Records(dir), Records(smoke_));
  EXPECT_TRUE(fs::exists(dir + "/summary.json"));
  // a finished folder: nothing to run
  const Result again = Shell(std::string(PCHEKOV_CLI_PATH) + Args(dir, 2, "--no-plots"));
  ASSERT_EQ(again.status, 0) << again.err;
  EXPECT_NE(again.err.find("0 to run"), std::string::npos) << again.err;
  EXPECT_EQ(Lines(dir + "/cases.jsonl"), after);
  // without plots, the rewritten summary lists none
  EXPECT_TRUE(json::parse(ReadFile(dir + "/summary.json")).at("plots").empty());
  EXPECT_EQ(ReadFile(dir + "/summary.md").find("Plots:"), std::string::npos);
}

// writes `dir` as a run of the first `cases` of the smoke folder's cases would have left it
void WriteFirstCases(const std::string& smoke, const std::string& dir, int cases) {
  fs::create_directories(dir);
  json config = json::parse(ReadFile(smoke + "/config.json"));
  config["cases"] = cases;
  std::ofstream(dir + "/config.json") << config.dump(2);
  json queries = json::parse(ReadFile(smoke + "/queries.json"));
  queries.erase(queries.begin() + cases, queries.end());
  std::ofstream(dir + "/queries.json") << queries.dump() << "\n";
  std::ofstream records(dir + "/cases.jsonl");
  for (const std::string& line : Lines(smoke + "/cases.jsonl")) {
    if (json::parse(line).at("case").get<int>() < cases) records << line << "\n";
  }
}

// --trajectory-samples under the union measure only reports the whole-motion risk: the config
// records its settings (and no measure), each executed plan gets one, and the plans and rates
// are the smoke run's
TEST_F(ExperimentSmoke, ReportsWholeMotionRisksWithoutChangingTheUnionPlans) {
  ASSERT_EQ(first_.status, 0) << first_.err;
  constexpr int kFewer = 2;
  const std::string dir = root_ + "/motion";
  const Result r = Shell(std::string(PCHEKOV_CLI_PATH) +
                         Args(dir, 2, "--no-plots --trajectory-samples 64", kFewer));
  ASSERT_EQ(r.status, 0) << r.err;
  const json config = json::parse(ReadFile(dir + "/config.json"));
  EXPECT_EQ(config.at("planner").at("trajectory_risk").at("samples"), 64);
  EXPECT_FALSE(config.at("planner").contains("risk_measure"));
  const std::map<int, json> smoke = Records(smoke_);
  int estimated = 0;
  for (auto [index, record] : Records(dir)) {
    for (const char* planner : {"chekov", "pchekov"}) {
      json& o = record[planner];
      if (!o.at("executed").get<bool>()) continue;
      const json m = o.at("motion_risk");
      EXPECT_EQ(m.at("samples"), 64);
      EXPECT_LE(m.at("interval")[0].get<double>(), m.at("estimate").get<double>());
      ++estimated;
      o.erase("motion_risk");
    }
    EXPECT_EQ(record, smoke.at(index)) << "case " << index;
  }
  EXPECT_GT(estimated, 0);
  const json summary = json::parse(ReadFile(dir + "/summary.json"));
  EXPECT_TRUE(summary.contains("motion_risk"));
}

TEST_F(ExperimentSmoke, GrowsToMoreCasesKeepingTheFinishedOnes) {
  ASSERT_EQ(first_.status, 0) << first_.err;
  constexpr int kFewer = 3;
  const std::string dir = root_ + "/grow";
  WriteFirstCases(smoke_, dir, kFewer);
  const std::vector<std::string> before = Lines(dir + "/cases.jsonl");
  ASSERT_EQ(before.size(), static_cast<size_t>(kFewer));
  const Result r = Shell(std::string(PCHEKOV_CLI_PATH) + Args(dir, 2, "--no-plots"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("growing from 3 to 5 cases"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("3 finished before, 2 to run"), std::string::npos) << r.err;
  const std::vector<std::string> after = Lines(dir + "/cases.jsonl");
  ASSERT_EQ(after.size(), static_cast<size_t>(kCases));
  for (int i = 0; i < kFewer; ++i) EXPECT_EQ(after[i], before[i]) << i;
  // the grown folder is the 5-case run's, up to wall-clock times
  EXPECT_EQ(Records(dir), Records(smoke_));
  EXPECT_EQ(json::parse(ReadFile(dir + "/config.json")),
            json::parse(ReadFile(smoke_ + "/config.json")));
  EXPECT_EQ(json::parse(ReadFile(dir + "/queries.json")),
            json::parse(ReadFile(smoke_ + "/queries.json")));

  // never fewer cases than the folder holds
  const Result fewer = Shell(std::string(PCHEKOV_CLI_PATH) + Args(dir, 2, "", kCases - 1));
  EXPECT_EQ(fewer.status, 1) << fewer.err;
  EXPECT_NE(fewer.err.find("cases 5 there, 4 now); a folder grows to more cases, never fewer"),
            std::string::npos)
      << fewer.err;
  EXPECT_EQ(Lines(dir + "/cases.jsonl"), after);

  // a folder whose cases are not the first of the new ones is refused and left as it was
  const std::string other = root_ + "/grow_other";
  WriteFirstCases(smoke_, other, kFewer);
  json queries = json::parse(ReadFile(other + "/queries.json"));
  std::swap(queries[0], queries[1]);
  std::ofstream(other + "/queries.json") << queries.dump() << "\n";
  const std::string config = ReadFile(other + "/config.json");
  const Result mixed = Shell(std::string(PCHEKOV_CLI_PATH) + Args(other, 2));
  EXPECT_EQ(mixed.status, 1) << mixed.err;
  EXPECT_NE(mixed.err.find("its 3 cases are not the first of the 5 cases now asked for"),
            std::string::npos)
      << mixed.err;
  EXPECT_EQ(ReadFile(other + "/config.json"), config);
  EXPECT_EQ(Lines(other + "/cases.jsonl").size(), static_cast<size_t>(kFewer));
}

TEST_F(ExperimentSmoke, RefusesAFolderOfAnotherConfiguration) {
  ASSERT_EQ(first_.status, 0) << first_.err;
  const std::string before = ReadFile(smoke_ + "/cases.jsonl");
  const Result r = Shell(std::string(PCHEKOV_CLI_PATH) + Args(smoke_, 2, "--nodes 3"));
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_EQ(r.err.rfind("pchekov: error: ", 0), 0u) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find("another configuration"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("risk.nodes 2 there, 3 now"), std::string::npos) << r.err;
  EXPECT_EQ(ReadFile(smoke_ + "/cases.jsonl"), before);
  // the built-in subproblem solver (the default) is recorded and Ipopt is not, so that folders
  // made when Ipopt was the default stay valid under --subproblem-solver ipopt
  EXPECT_NE(ReadFile(smoke_ + "/config.json").find("\"ipopt_subproblems\": false"),
            std::string::npos);
  const Result q =
      Shell(std::string(PCHEKOV_CLI_PATH) + Args(smoke_, 2, "--subproblem-solver ipopt"));
  EXPECT_EQ(q.status, 1) << q.err;
  EXPECT_NE(q.err.find("planner.ipopt_subproblems false there, absent now"), std::string::npos)
      << q.err;
  EXPECT_EQ(ReadFile(smoke_ + "/cases.jsonl"), before);
  // the union risk measure (the default) is not recorded, the trajectory measure is
  EXPECT_EQ(ReadFile(smoke_ + "/config.json").find("risk_measure"), std::string::npos);
  const Result m =
      Shell(std::string(PCHEKOV_CLI_PATH) + Args(smoke_, 2, "--risk-measure trajectory"));
  EXPECT_EQ(m.status, 1) << m.err;
  EXPECT_NE(m.err.find("planner.risk_measure missing there"), std::string::npos) << m.err;
  EXPECT_EQ(ReadFile(smoke_ + "/cases.jsonl"), before);
  // the same for the control period (0: one control step per waypoint interval)
  EXPECT_EQ(ReadFile(smoke_ + "/config.json").find("control_period"), std::string::npos);
  const Result c = Shell(std::string(PCHEKOV_CLI_PATH) + Args(smoke_, 2, "--control-period 0.05"));
  EXPECT_EQ(c.status, 1) << c.err;
  EXPECT_NE(c.err.find("lqg.control_period missing there"), std::string::npos) << c.err;
  EXPECT_EQ(ReadFile(smoke_ + "/cases.jsonl"), before);
  // a folder with records but no configuration is not taken over either
  const std::string stray = root_ + "/stray";
  fs::create_directories(stray);
  std::ofstream(stray + "/cases.jsonl") << "{}\n";
  const Result s = Shell(std::string(PCHEKOV_CLI_PATH) + Args(stray, 2));
  EXPECT_EQ(s.status, 1) << s.err;
  EXPECT_NE(s.err.find("no config.json"), std::string::npos) << s.err;
}

TEST_F(ExperimentSmoke, MpiRunEqualsSingleProcessRun) {
#ifndef PCHEKOV_CLI_WITH_MPI
  GTEST_SKIP() << "the CLI was built without MPI (libopenmpi-dev not found by CMake)";
#endif
  if (Shell("command -v mpirun").status != 0) GTEST_SKIP() << "mpirun is not installed";
  ASSERT_EQ(first_.status, 0) << first_.err;
  const std::string dir = root_ + "/mpi";
  // as root, OpenMPI needs both variables; no CMA in containers
  const std::string env =
      "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 "
      "OMPI_MCA_btl_vader_single_copy_mechanism=none OMPI_MCA_rmaps_base_oversubscribe=1 "
#if defined(__SANITIZE_ADDRESS__)
      // OpenMPI's own MPI_Init/MPI_Finalize leave about 120 KB per rank unfreed (a program that
      // does nothing else leaks the same under ASan), mostly in components it has unloaded by
      // exit, so LeakSanitizer cannot suppress them by library; the ranks skip leak checking
      "ASAN_OPTIONS=detect_leaks=0 "
#endif
      ;
  const Result r =
      Shell(env + "mpirun -np 2 " + std::string(PCHEKOV_CLI_PATH) + Args(dir, 1, "--no-plots"));
  ASSERT_EQ(r.status, 0) << r.out << r.err;
  EXPECT_NE(r.err.find("on 2 ranks"), std::string::npos) << r.err;
  EXPECT_EQ(Records(dir), Records(smoke_));
  const json a = WithoutTimes(json::parse(ReadFile(dir + "/summary.json")));
  const json b = WithoutTimes(json::parse(ReadFile(smoke_ + "/summary.json")));
  EXPECT_EQ(a.at("table")[2], b.at("table")[2]);   // overall collision rates
  EXPECT_EQ(a.at("table")[3], b.at("table")[3]);
  EXPECT_EQ(a.at("breakdown"), b.at("breakdown"));
  EXPECT_EQ(ReadFile(dir + "/queries.json"), ReadFile(smoke_ + "/queries.json"));
}

}  // namespace
}  // namespace pchekov
