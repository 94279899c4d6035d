// A repository scene with its checker and a small cached roadmap, shared by the planner tests.
#pragma once

#include <map>
#include <memory>
#include <string>

#include "pchekov/collision.h"
#include "pchekov/roadmap.h"
#include "pchekov/robot.h"
#include "test_util.h"

namespace pchekov::test {

// built once per test program (the roadmap is cached in /tmp/pchekov_test_cache)
struct PlanningScene {
  explicit PlanningScene(const std::string& scene)
      : robot(Robot::Load(SourcePath(scene))), checker(robot),
        roadmap(Roadmap::LoadOrBuild(checker, Settings(), "/tmp/pchekov_test_cache")) {}
  static RoadmapSettings Settings() {
    RoadmapSettings settings;
    settings.nodes = 300;
    return settings;
  }
  Robot robot;
  CollisionChecker checker;
  Roadmap roadmap;
};

// the scene at `scene` (a path relative to the repository), made on first use
inline PlanningScene& Scene(const std::string& scene) {
  static std::map<std::string, std::unique_ptr<PlanningScene>> scenes;
  auto& slot = scenes[scene];
  if (!slot) slot = std::make_unique<PlanningScene>(scene);
  return *slot;
}

}  // namespace pchekov::test
