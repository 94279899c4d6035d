// Plans as JSON files: what the planner writes and the executor and renderer read.
#pragma once

#include <string>
#include <vector>

#include "pchekov/lqg.h"
#include "pchekov/path.h"
#include "pchekov/pchekov.h"
#include "pchekov/planner.h"
#include "pchekov/render.h"
#include "pchekov/robot.h"

namespace pchekov {

// The saved form of a plan (format version 2). docs/file-formats.md documents every field.
struct PlanFile {
  int version = 2;
  std::string scene;                    // scene file the plan was made in
  std::string model_hash;               // Robot::model_hash() of that scene
  std::string arm;                      // "right"
  std::vector<std::string> joints;      // planning-arm joint names, in q order
  std::string planner;                  // "chekov" (deterministic) or "p-chekov"
  std::string status;                   // ToString(PlanStatus)
  std::string message;
  std::string seed;                     // which seed path TrajOpt succeeded from
  double cost = 0;                      // TrajOpt objective
  double path_length = 0;               // joint-space length of the waypoints (rad)
  PlanTimings timings;
  Trajectory trajectory;                // waypoints (empty unless status is success)
  std::vector<double> clearance;        // (T) minimum signed distance per waypoint (m)

  // Uncertainty, in every successful plan (deterministic ones too, so that their risk is known).
  NoiseModel noise;
  LqgSettings lqg;
  std::vector<Eigen::MatrixXd> lqr_gains;     // (T - 1) L_t (dof x 2dof)
  std::vector<Eigen::MatrixXd> kalman_gains;  // (T) K_t (2dof x m)
  std::vector<Eigen::MatrixXd> covariance;    // (T) joint-position covariance of the true state
  std::vector<double> risk;                   // (T) estimated collision probability per waypoint
  std::vector<double> bound;                  // (T) allocated risk per waypoint (discrete mode)
  std::vector<double> segment_risk;           // (T - 1) per segment (continuous mode)
  std::vector<double> segment_bound;          // (T - 1) allocated risk per segment (continuous)
  RiskSettings risk_settings;                 // estimator, nodes, samples, seed, mode
  double chance = 0;                          // Delta the risk was assessed against
  double total_risk = 0;                      // estimated total (sum) risk in risk_settings.mode
  bool chance_constraint_met = false;         // every risk within its bound (so total <= chance)
  std::string pchekov_status;                 // ToString(PChekovStatus) of the risk assessment
  std::vector<PChekovIteration> iterations;   // p-Chekov's iteration log
  // the whole motion's collision probability with its interval (EstimateMotionRisk): estimate,
  // lower, upper, confidence, samples are saved; samples 0: not estimated, not written
  MotionRisk trajectory_risk;
};

// The saved form of a Chekov result for `robot`'s scene (no uncertainty fields).
PlanFile MakePlanFile(const Robot& robot, const PlanResult& result);

// The saved form of a p-Chekov result, or of a deterministic plan's EvaluatePlanRisk, with the
// noise model, gains, covariances, risks and allocation. `planner` is "p-chekov" or "chekov".
PlanFile MakePlanFile(const Robot& robot, const PChekovResult& result,
                      const PChekovSettings& settings, const std::string& planner);

std::string PlanToJson(const PlanFile& plan);

// Parses PlanToJson's output. Throws pchekov::Error naming `source` and the field for
// malformed JSON, an unsupported version, a missing or mistyped field, wrong sizes, or
// non-finite values.
PlanFile PlanFromJson(const std::string& text, const std::string& source);

// Throws pchekov::Error unless `plan` was made for `robot`'s scene (model hash, arm, joints).
void CheckPlanMatches(const PlanFile& plan, const Robot& robot, const std::string& source);

// What an execution of a saved plan runs with: the plan's noise model and LQG-MP of its
// trajectory with its LQG settings (the robot's noise model and the default settings for a plan
// that has none), with the plan's own LQR and Kalman gains when it has them.
struct PlanController {
  NoiseModel noise;
  LqgResult lqg;
  bool plan_gains = false;  // the gains are the plan's ("plan"), else recomputed ("recomputed")
};
// Throws pchekov::Error naming `source` when the plan's gains differ from LQG-MP's by more than
// 1e-6 (relative): the plan was made by another build and must be planned again. `pchekov
// execute` and the Python module's execute() use it.
PlanController PlanExecutionController(const PlanFile& plan, const Robot& robot,
                                       const std::string& source);

// What the renderer shows of a saved plan, with its executions when given (null: none).
RiskPanel PanelOf(const PlanFile& plan, const ExecutionResult* execution = nullptr);

}  // namespace pchekov
