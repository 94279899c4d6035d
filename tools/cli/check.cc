// pchekov check: is a configuration in collision, with what, and how far from obstacles.
#include <spdlog/fmt/fmt.h>

#include <cstdio>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "pchekov/collision.h"
#include "pchekov/io.h"
#include "pchekov/robot.h"

namespace pchekov::cli {
namespace {

struct CheckOptions {
  std::string scene = "pole";
  std::string arm;  // empty: the scene's planning arm
  std::string q;                // empty: the home pose
  double query_distance = 0.3;  // m
  bool json = false;
};

int RunCheck(const CheckOptions& options) {
  const Robot robot = Robot::Load(ResolveScene(options.scene), options.arm);
  const Eigen::VectorXd q = options.q.empty() ? robot.HomeArm() : ParseVector(options.q, "--q");
  robot.CheckConfiguration(q, "--q");
  CollisionSettings settings;
  settings.max_query_distance = options.query_distance;
  const CollisionChecker checker(robot, settings);

  const auto pairs = checker.CollidingPairs(q);
  const auto proximities = checker.Proximities(q, options.query_distance);
  if (options.json) {
    nlohmann::json out;
    out["scene"] = robot.scene_path();
    out["joints"] = robot.joint_names();
    out["q"] = std::vector<double>(q.data(), q.data() + q.size());
    out["collision"] = !pairs.empty();
    out["colliding_pairs"] = nlohmann::json::array();
    for (const auto& p : pairs) out["colliding_pairs"].push_back({p.first, p.second});
    if (proximities.empty()) {
      out["min_distance"] = nullptr;
    } else {
      const Proximity& c = proximities.front();
      out["min_distance"] = c.distance;
      out["closest_pair"] = {checker.GeomName(c.geom_arm), checker.GeomName(c.geom_other)};
    }
    out["query_distance"] = options.query_distance;
    fmt::print("{}\n", out.dump(2));
  } else {
    fmt::print("scene:      {}\n", robot.scene_path());
    fmt::print("q (rad):   ");
    for (int i = 0; i < q.size(); ++i) fmt::print(" {}={:.4f}", robot.joint_names()[i], q[i]);
    fmt::print("\ncollision:  {}\n", pairs.empty() ? "no" : "yes");
    for (const auto& p : pairs) fmt::print("  {} -- {}\n", p.first, p.second);
    if (proximities.empty()) {
      fmt::print("min distance: > {:.3f} m (nothing within the query distance)\n",
                 options.query_distance);
    } else {
      const Proximity& c = proximities.front();
      fmt::print("min distance: {:.4f} m ({} -- {})\n", c.distance, checker.GeomName(c.geom_arm),
                 checker.GeomName(c.geom_other));
    }
  }
  return pairs.empty() ? 0 : 3;
}

}  // namespace

void AddCheckCommand(CLI::App& app, Run& run) {
  auto options = std::make_shared<CheckOptions>();
  CLI::App* cmd = app.add_subcommand(
      "check", "Report whether an arm configuration collides, with which geoms, and its minimum "
               "distance to obstacles. Exit status: 0 free, 3 in collision, 1 error.");
  AddSceneOption(*cmd, options->scene, options->arm);
  cmd->add_option("--q", options->q,
                  "the planning arm's joint values in rad, comma-separated, one per joint in "
                  "the order the scene declares them (default: the scene's home keyframe)");
  cmd->add_option("--query-distance", options->query_distance,
                  "how far to look for the nearest obstacle (m)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_flag("--json", options->json, "print JSON instead of text");
  cmd->callback([&run, options] { run = [options] { return RunCheck(*options); }; });
}

}  // namespace pchekov::cli
