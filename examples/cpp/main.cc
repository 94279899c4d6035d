// Plans a motion past the pole with p-Chekov under a chance constraint of 0.1, estimates its
// collision risk, executes it 100 times in MuJoCo's full dynamics under the scene's noise model
// and prints the collision rates measured, with their 95% Clopper-Pearson intervals.
//
//   pchekov_example [ROADMAP_MILESTONES]   (default 1000; the roadmap is cached in ./cache)
#include <Eigen/Core>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "pchekov/collision.h"
#include "pchekov/data.h"
#include "pchekov/evaluation.h"
#include "pchekov/executor.h"
#include "pchekov/pchekov.h"
#include "pchekov/risk.h"
#include "pchekov/roadmap.h"
#include "pchekov/robot.h"

void PrintRate(const char* what, const pchekov::CollisionRate& r) {
  std::printf("%s collision rate %d/%d = %.2f, 95%% interval [%.3f, %.3f]\n", what, r.collisions,
              r.runs, r.rate, r.lower, r.upper);
}

int main(int argc, char** argv) try {
  // the tabletop with the pole, from the installed data (share/pchekov/scenes)
  const std::string scene = pchekov::FindScene("pole");
  std::printf("scene %s\n", scene.c_str());
  const pchekov::Robot robot = pchekov::Robot::Load(scene);
  const pchekov::CollisionChecker checker(robot);

  // a roadmap of the arm's free space: built on first use, then loaded from the cache
  pchekov::RoadmapSettings roadmap_settings;
  if (argc > 1) roadmap_settings.nodes = std::atoi(argv[1]);  // Build() refuses fewer than 1
  const pchekov::Roadmap roadmap =
      pchekov::Roadmap::LoadOrBuild(checker, roadmap_settings, "cache");

  // from one side of the pole to the other (rad, the arm's 7 joints)
  Eigen::VectorXd start(7), goal(7);
  start << 0.8027, -0.0634, 0.7065, 0.7107, -0.9147, 1.5849, 1.7521;
  goal << 0.0057, -0.4797, 0.6632, 2.0089, -1.6010, 0.8813, 1.1445;

  pchekov::PChekovSettings settings;
  settings.chance = 0.1;  // bound on the probability of any collision along the motion
  const pchekov::PChekovResult result =
      pchekov::PChekov(checker, roadmap, settings).Plan(start, goal);
  if (result.plan.status != pchekov::PlanStatus::kSuccess) {
    std::fprintf(stderr, "no plan: %s\n", result.message.c_str());
    return 1;
  }
  const pchekov::Trajectory& trajectory = result.plan.trajectory;
  std::printf("p-Chekov: %s after %zu iteration(s), %d waypoints, %.2f s of motion\n",
              pchekov::ToString(result.status).c_str(), result.iterations.size(),
              trajectory.size(), trajectory.duration());

  // the risk of that trajectory under LQG-MP's covariances, with 4 times p-Chekov's samples
  pchekov::RiskSettings risk_settings;
  risk_settings.samples *= 4;
  const pchekov::TrajectoryRisk risk = pchekov::EstimateTrajectoryRisk(
      checker, trajectory, result.lqg.PositionCovariances(), risk_settings);
  std::printf("estimated collision risk %.4f (p-Chekov's estimate %.4f, chance %.2f)\n",
              risk.total, result.risk.total, settings.chance);

  // 100 noisy executions (ExecutionSettings' default), judged by the paper's rule
  const pchekov::ExecutionResult runs =
      pchekov::Execute(robot, trajectory, robot.noise(), result.lqg);
  const pchekov::ExecutionVerdict verdict = pchekov::Evaluate(runs, settings.chance);
  PrintRate("continuous-time", verdict.continuous);
  PrintRate("discrete-time  ", verdict.discrete);
  std::printf("chance constraint %s (at most 1.5 x %.2f of the runs collide)\n",
              verdict.satisfies_continuous ? "satisfied" : "NOT satisfied", settings.chance);
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "pchekov_example: %s\n", e.what());
  return 1;
}
