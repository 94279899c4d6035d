// pchekov queries: sample start/goal pairs for experiments.
#include <spdlog/fmt/fmt.h>

#include <cstdio>

#include "commands.h"
#include "pchekov/collision.h"
#include "pchekov/io.h"
#include "pchekov/queries.h"

namespace pchekov::cli {
namespace {

struct QueriesOptions {
  std::string scene = "pole";
  std::string arm;  // empty: the scene's planning arm
  int count = 10;
  unsigned seed = 1;
  double near_limit_share = 0.1;
  std::string out;  // empty: stdout
};

int RunQueries(const QueriesOptions& o) {
  const Robot robot = Robot::Load(ResolveScene(o.scene), o.arm);
  const CollisionChecker checker(robot);
  QuerySettings settings;
  settings.near_limit_share = o.near_limit_share;
  const auto queries = SampleQueries(checker, o.count, o.seed, settings);
  const std::string json = QueriesToJson(queries);
  if (o.out.empty()) {
    std::fputs(json.c_str(), stdout);
  } else {
    WriteFileAtomic(o.out, json);
    fmt::print(stderr, "wrote {} queries to {}\n", o.count, o.out);
  }
  return 0;
}

}  // namespace

void AddQueriesCommand(CLI::App& app, Run& run) {
  auto o = std::make_shared<QueriesOptions>();
  CLI::App* cmd = app.add_subcommand(
      "queries",
      "Sample collision-free start/goal pairs in the query regions the scene declares "
      "(pchekov:queries:*; without them, anywhere within the arm's reach). Same seed, same "
      "file.");
  AddSceneOption(*cmd, o->scene, o->arm);
  cmd->add_option("--count", o->count, "number of queries")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000000));
  cmd->add_option("--seed", o->seed, "random seed")->capture_default_str();
  cmd->add_option("--near-limit-share", o->near_limit_share,
                  "share of queries with a joint in the outer 10% of its range")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--out", o->out, "output JSON file (default: standard output)");
  cmd->callback([&run, o] { run = [o] { return RunQueries(*o); }; });
}

}  // namespace pchekov::cli
