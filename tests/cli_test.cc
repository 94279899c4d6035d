// The pchekov command line: exit codes, one-line errors, parseable output.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include <unistd.h>

#include "test_util.h"

namespace pchekov {
namespace {

using Result = test::CommandResult;

Result RunCli(const std::string& args) {
  return test::RunCommand(std::string(PCHEKOV_CLI_PATH) + " " + args);
}

// exits 1 with exactly one line on stderr that contains `needle`
void ExpectOneLineError(const std::string& args, const std::string& needle) {
  const Result r = RunCli(args);
  EXPECT_EQ(r.status, 1) << args << "\n" << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << args << "\n" << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << "\n" << r.err;
  EXPECT_EQ(r.err.rfind("pchekov: error: ", 0), 0u) << r.err;
}

TEST(Cli, HelpListsSubcommands) {
  const Result r = RunCli("--help");
  EXPECT_EQ(r.status, 0);
  EXPECT_NE(r.out.find("check"), std::string::npos);
  EXPECT_NE(r.out.find("bench"), std::string::npos);
  const Result check = RunCli("check --help");
  EXPECT_EQ(check.status, 0);
  EXPECT_NE(check.out.find("--q"), std::string::npos);
  EXPECT_NE(check.out.find("--scene"), std::string::npos);
}

TEST(Cli, CheckRejectsBadInputWithOneLine) {
  ExpectOneLineError("check --scene /nonexistent.xml", "/nonexistent.xml");
  test::TempFile bad("<mujoco><worldbody>");
  ExpectOneLineError("check --scene " + bad.path(), bad.path());
  test::TempFile armless("<mujoco><worldbody/></mujoco>");
  ExpectOneLineError("check --scene " + armless.path(), "declares no arm: add <text name=\"pchekov:arm:NAME:joints\"");
  ExpectOneLineError("check --scene pole --q 0,0,0", "expected 7 joint values, got 3");
  ExpectOneLineError("check --scene pole --q 0,0,nan,0,0,0,0", "'nan' is not a finite number");
  ExpectOneLineError("check --scene pole --q 0,0,0,0,0,0,x", "'x' is not a number");
  ExpectOneLineError("check --scene pole --q 0,3,0,0,0,0,0", "right_s1 = 3 rad is outside its limits");
}

// --scene takes a path or a name in the data folder (data.h), which PCHEKOV_DATA_DIR moves
TEST(Cli, SceneNamesAreLookedUpInTheDataFolder) {
  ExpectOneLineError("check --scene nope",
                     "--scene: no scene file 'nope', nor a scene of that name in ");
  ExpectOneLineError("check --scene nope", "(it holds: container, iiwa_shelf, pole, pole_left, pole_uncertain)");
  const Result moved = test::RunCommand("PCHEKOV_DATA_DIR=/nonexistent " +
                                        std::string(PCHEKOV_CLI_PATH) + " check --scene pole");
  EXPECT_EQ(moved.status, 1);
  EXPECT_EQ(moved.err,
            "pchekov: error: --scene: no scene file 'pole', nor a scene of that name in "
            "/nonexistent/scenes, which does not exist; give a scene file's path, or set "
            "PCHEKOV_DATA_DIR to a folder with scenes/\n");
}

// --noise-scale is checked by the parser, before any work, in both commands that take it
TEST(Cli, NoiseScaleMustBePositiveAndFinite) {
  for (const char* command : {"plan --goal 0,0,0,0,0,0,0 --out /tmp/pchekov_cli_test_never.json",
                              "experiment --out /tmp/pchekov_cli_test_never"}) {
    for (const char* value : {"0", "-1", "inf", "x"}) {
      const Result r = RunCli(std::string(command) + " --noise-scale " + value);
      EXPECT_NE(r.status, 0) << command << " " << value;
      EXPECT_NE(r.err.find(std::string("--noise-scale: must be a positive finite number, got '") +
                           value + "'"),
                std::string::npos)
          << r.err;
    }
  }
  EXPECT_FALSE(std::ifstream("/tmp/pchekov_cli_test_never.json").good());
  EXPECT_FALSE(std::ifstream("/tmp/pchekov_cli_test_never/config.json").good());
}

// --initial-hit-in: a non-negative finite number (parser), within the checker's query range
// (library), before any work, in every command that takes it
TEST(Cli, InitialHitInMustBeNonNegativeAndWithinTheQueryRange) {
  for (const char* command :
       {"plan --goal 0,0,0,0,0,0,0 --out /tmp/pchekov_cli_test_never.json",
        "experiment --out /tmp/pchekov_cli_test_never", "bench pchekov --queries 1"}) {
    for (const char* value : {"-0.01", "inf", "x"}) {
      const Result r = RunCli(std::string(command) + " --initial-hit-in " + value);
      EXPECT_NE(r.status, 0) << command << " " << value;
      EXPECT_NE(r.err.find(std::string("--initial-hit-in: must be a non-negative finite number, "
                                       "got '") +
                           value + "'"),
                std::string::npos)
          << r.err;
    }
    // refused before the roadmap is built (that takes half a minute): nothing is cached
    const std::string cache = "/tmp/pchekov_cli_test_no_roadmap_" + std::to_string(::getpid());
    const Result r = RunCli(std::string(command) + " --initial-hit-in 0.5 --cache-dir " + cache);
    EXPECT_EQ(r.status, 1) << command;
    EXPECT_NE(r.err.find("initial_hit_in 0.5 m is beyond the largest hit-in distance"),
              std::string::npos)
        << r.err;
    EXPECT_FALSE(std::filesystem::exists(cache)) << command;
  }
  EXPECT_FALSE(std::ifstream("/tmp/pchekov_cli_test_never.json").good());
  EXPECT_FALSE(std::ifstream("/tmp/pchekov_cli_test_never/config.json").good());
}

// --subproblem-solver names one of the two solvers, in every command that takes it, and its
// help gives the default
TEST(Cli, SubproblemSolverIsIpoptOrInteriorPoint) {
  for (const char* command : {"plan --goal 0,0,0,0,0,0,0 --out /tmp/pchekov_cli_test_never.json",
                              "experiment --out /tmp/pchekov_cli_test_never",
                              "bench pchekov --queries 1", "bench plan --queries 1"}) {
    const Result r = RunCli(std::string(command) + " --subproblem-solver mumps");
    EXPECT_GE(r.status, 105) << command << "\n" << r.err;
    EXPECT_NE(r.err.find("--subproblem-solver"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("mumps"), std::string::npos) << r.err;
    const std::string help_command =
        std::string(command).substr(0, std::string(command).find(" -"));
    const Result help = RunCli(help_command + " --help");
    EXPECT_NE(help.out.find("--subproblem-solver TEXT:{ipopt,interior-point}=interior-point"),
              std::string::npos)
        << help_command << "\n"
        << help.out;
  }
  EXPECT_FALSE(std::ifstream("/tmp/pchekov_cli_test_never.json").good());
  EXPECT_FALSE(std::ifstream("/tmp/pchekov_cli_test_never/config.json").good());
}

// --risk-measure names one of the two measures in every command that takes it
TEST(Cli, RiskMeasureIsUnionOrTrajectory) {
  for (const char* command : {"plan --goal 0,0,0,0,0,0,0 --out /tmp/pchekov_cli_test_never.json",
                              "experiment --out /tmp/pchekov_cli_test_never",
                              "bench pchekov --queries 1"}) {
    const Result r = RunCli(std::string(command) + " --risk-measure sum");
    EXPECT_GE(r.status, 105) << command << "\n" << r.err;
    EXPECT_NE(r.err.find("--risk-measure"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("sum"), std::string::npos) << r.err;
    const std::string help_command =
        std::string(command).substr(0, std::string(command).find(" -"));
    const Result help = RunCli(help_command + " --help");
    EXPECT_NE(help.out.find("--risk-measure TEXT:{union,trajectory}=union"), std::string::npos)
        << help_command << "\n"
        << help.out;
    EXPECT_NE(help.out.find("--trajectory-samples INT:INT in [0 - 1000000]=1024"),
              std::string::npos)
        << help_command << "\n"
        << help.out;
  }
  EXPECT_FALSE(std::ifstream("/tmp/pchekov_cli_test_never.json").good());
}

TEST(Cli, ControlPeriodMustBeNonNegativeAndFinite) {
  for (const char* command :
       {"plan --goal 0,0,0,0,0,0,0 --out /tmp/pchekov_cli_test_never.json",
        "experiment --out /tmp/pchekov_cli_test_never", "bench pchekov --queries 1"}) {
    for (const char* value : {"-0.05", "inf"}) {
      const Result r = RunCli(std::string(command) + " --control-period " + value);
      EXPECT_GE(r.status, 105) << command << "\n" << r.err;
      EXPECT_NE(r.err.find("--control-period"), std::string::npos) << r.err;
      EXPECT_NE(r.err.find(value), std::string::npos) << r.err;
    }
    const std::string help_command =
        std::string(command).substr(0, std::string(command).find(" -"));
    const Result help = RunCli(help_command + " --help");
    EXPECT_NE(help.out.find("--control-period FLOAT"), std::string::npos) << help_command << "\n"
                                                                          << help.out;
  }
  EXPECT_FALSE(std::ifstream("/tmp/pchekov_cli_test_never.json").good());
  EXPECT_FALSE(std::ifstream("/tmp/pchekov_cli_test_never/config.json").good());
}

// plan's --no-time-limit lifts TrajOpt's own limit too; it cannot be combined with --time-limit
TEST(Cli, PlanNoTimeLimitExcludesTimeLimit) {
  const Result help = RunCli("plan --help");
  EXPECT_NE(help.out.find("--no-time-limit"), std::string::npos) << help.out;
  const Result both = RunCli(
      "plan --goal 0,0,0,0,0,0,0 --no-time-limit --time-limit 5 --out "
      "/tmp/pchekov_cli_test_never.json");
  EXPECT_GE(both.status, 105) << both.err;
  EXPECT_NE(both.err.find("--time-limit excludes --no-time-limit"), std::string::npos) << both.err;
  EXPECT_FALSE(std::ifstream("/tmp/pchekov_cli_test_never.json").good());
}

TEST(Cli, CheckReportsFreeAndCollidingConfigurations) {
  const Result home = RunCli("check --scene pole --json");
  ASSERT_EQ(home.status, 0) << home.err;
  const auto json = nlohmann::json::parse(home.out);
  EXPECT_FALSE(json["collision"].get<bool>());
  EXPECT_EQ(json["q"].size(), 7u);
  // the wrist down in the table top
  const Result down = RunCli("check --scene pole --q 0.4308,0.2360,0,0.0780,0,1.3152,0.2076");
  EXPECT_EQ(down.status, 3) << down.out << down.err;
  EXPECT_NE(down.out.find("collision:  yes"), std::string::npos) << down.out;
  EXPECT_NE(down.out.find("table"), std::string::npos) << down.out;
}


// every command on the second robot, the iiwa at its shelf (a small roadmap in a folder of
// the test's own): the scene's declaration reaches every command, and their files carry the
// iiwa's joints
TEST(Cli, EveryCommandRunsOnTheIiwa) {
  const std::string dir = "/tmp/pchekov_iiwa_cli_" + std::to_string(::getpid());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string roadmap = " --cache-dir " + dir + " --roadmap-nodes 300";
  const Result check = RunCli("check --scene iiwa_shelf --json");
  ASSERT_EQ(check.status, 0) << check.err;
  EXPECT_FALSE(nlohmann::json::parse(check.out).at("collision").get<bool>());

  const Result queries = RunCli("queries --scene iiwa_shelf --count 4 --seed 1 --out " + dir + "/q.json");
  ASSERT_EQ(queries.status, 0) << queries.err;
  std::ifstream in(dir + "/q.json");
  const nlohmann::json q = nlohmann::json::parse(in);
  ASSERT_EQ(q.size(), 4u);
  // one deterministic plan among the four queries (a 300-node roadmap misses some)
  auto values = [](const nlohmann::json& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ",") + std::to_string(x.get<double>());
    return s;
  };
  std::string query;
  for (const auto& entry : q) {
    ASSERT_EQ(entry.at("start").size(), 7u);
    const std::string candidate = " --start " + values(entry.at("start")) + " --goal " + values(entry.at("goal"));
    if (RunCli("plan --scene iiwa_shelf --deterministic --samples 64" + roadmap + candidate +
               " --out " + dir + "/chekov.json").status == 0) {
      query = candidate;
      break;
    }
  }
  ASSERT_FALSE(query.empty()) << "no query of 4 planned";
  const Result pchekov = RunCli("plan --scene iiwa_shelf --chance 0.1 --samples 64" + roadmap +
                                query + " --out " + dir + "/pchekov.json");
  EXPECT_TRUE(pchekov.status == 0 || pchekov.status == 5) << pchekov.err;
  std::ifstream plan_in(dir + "/pchekov.json");
  const nlohmann::json plan = nlohmann::json::parse(plan_in);
  EXPECT_EQ(plan.at("arm"), "iiwa");
  EXPECT_EQ(plan.at("joints").front(), "iiwa_joint_1");
  EXPECT_EQ(plan.at("joints").size(), 7u);

  for (const char* name : {"chekov", "pchekov"}) {
    const Result e = RunCli(std::string("execute --runs 10 --seed 1 --plan ") + dir + "/" + name +
                            ".json --out " + dir + "/" + name + "_exec.json");
    EXPECT_EQ(e.status, 0) << e.err;
  }
  const Result summary = RunCli("summary --plan " + dir + "/chekov.json --exec " + dir +
                                "/chekov_exec.json --plan " + dir + "/pchekov.json --exec " + dir +
                                "/pchekov_exec.json");
  EXPECT_EQ(summary.status, 0) << summary.err;
  EXPECT_NE(summary.out.find("p-chekov"), std::string::npos) << summary.out;
  const Result validate = RunCli("validate --runs 30 --plan " + dir + "/chekov.json");
  EXPECT_EQ(validate.status, 0) << validate.err;
  EXPECT_NE(validate.out.find("every model agrees"), std::string::npos) << validate.out;
  const Result render = RunCli("render --plan " + dir + "/pchekov.json --exec " + dir +
                               "/pchekov_exec.json --width 64 --height 48 --fps 1 --hold 0 --out " +
                               dir + "/frames/");
  EXPECT_EQ(render.status, 0) << render.err;
  EXPECT_TRUE(std::filesystem::exists(dir + "/frames.png") ||
              !std::filesystem::is_empty(dir + "/frames"))
      << render.out << render.err;

  const Result experiment = RunCli("experiment --scene iiwa_shelf --preset smoke --cases 2 --no-plots" +
                                   roadmap + " --out " + dir + "/experiment");
  EXPECT_TRUE(experiment.status == 0 || experiment.status == 6) << experiment.err;
  std::ifstream summary_in(dir + "/experiment/summary.json");
  ASSERT_TRUE(summary_in.good());
  const nlohmann::json s = nlohmann::json::parse(summary_in);
  EXPECT_EQ(s.at("scene_name"), "KUKA iiwa 14 at a shelf");
  std::filesystem::remove_all(dir);
}

}  // namespace
// uncertain obstacles: a bad declaration and an estimator that cannot sample them are one-line
// errors, and nothing is written
TEST(Cli, UncertainObstacleErrorsWriteNothing) {
  const test::TempFile out("", ".json");
  std::remove(out.path().c_str());
  const test::TempFile bad(test::ProbeArmXml(
      "type='sphere' size='0.05'", "<body name='box_body' pos='1 1 1'><geom type='box' size='0.1 0.1 0.1'/></body>",
      "<numeric name='pchekov:obstacle:box_body:position_std' data='-0.01'/>"));
  ExpectOneLineError("plan --scene " + bad.path() + " --goal 0,0,0,0,0,0,0 --out " + out.path(),
                     "pchekov:obstacle:box_body:position_std: value -0.01 must be finite and >= 0");
  EXPECT_FALSE(std::ifstream(out.path()).good());
  ExpectOneLineError("plan --scene pole_uncertain --estimator gh --goal 0.3,-0.55,0,0.75,0,1.26,0 "
                     "--out " + out.path(),
                     "does not integrate over the scene's uncertain obstacles");
  EXPECT_FALSE(std::ifstream(out.path()).good());
}

}  // namespace pchekov
