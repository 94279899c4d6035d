// Validation of the linearized models behind the risk estimate: the double-integrator dynamics
// and the end-effector observation model of LQG-MP against the full MuJoCo model, LQG-MP's
// predicted state distributions against noisy executions in full dynamics, and a plan's
// predicted waypoint risks against the collision frequencies of those executions.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "pchekov/context.h"
#include "pchekov/evaluation.h"
#include "pchekov/executor.h"
#include "pchekov/lqg.h"
#include "pchekov/path.h"
#include "pchekov/robot.h"

namespace pchekov {

// What to run and the acceptance bounds of each model (docs/algorithms.md, "Model validation").
struct ValidationSettings {
  int runs = 1000;                     // noisy executions (>= 30)
  std::uint64_t seed = 1;              // executor batch seed
  double fd_step = 1e-6;               // central-difference step (rad, rad/s, rad/s^2)
  double probe_sigmas = 2.0;           // observation nonlinearity probed at this many std
  double dynamics_tolerance = 0.05;    // relative error of the per-interval [A B] and of M
  double jacobian_tolerance = 1e-5;    // relative error of H_t against finite differences
  double nonlinearity_tolerance = 0.05;  // relative first-order error of h(q) at probe_sigmas
  double covariance_tolerance = 0.05;  // model share of the covariance bound (see below)
  double nees_tolerance = 0.10;        // relative NEES error beyond the chi-square band
  double risk_tolerance = 0.02;        // absolute risk error beyond the Clopper-Pearson band
};

// One physics step (h) linearized at a waypoint's nominal state under the executor's computed
// torque: Phi (2dof x 2dof) = A_fd + B_fd dctrl/dx and Gamma (2dof x dof) = B_fd dctrl/du from
// mjd_transitionFD, against semi-implicit Euler of the double integrator, A_h = [[I, h I],
// [0, I]], B_h = [[h^2 I], [h I]]; and the step map held over the waypoint interval (n steps:
// Phi^n, sum_k Phi^k Gamma) against LqgResult's A and B.
struct StepLinearization {
  int waypoint = 0;
  double step_a_error = 0;      // |Phi - A_h|_F / |A_h - I|_F
  double step_b_error = 0;      // |Gamma - B_h|_F / |B_h|_F
  double interval_a_error = 0;  // |Phi^n - A|_F / |A - I|_F
  double interval_b_error = 0;  // |sum_k Phi^k Gamma - B|_F / |B|_F
};

// The interval map identified by least squares from the executions: x_{t+1} = A x_t + B u_t + m
// with u_t = L_t xh_t, pooled over all intervals and runs, and the residual covariance against M.
struct IdentifiedDynamics {
  int samples = 0;               // (run, interval) pairs used
  Eigen::MatrixXd A, B, M;       // identified (2dof x 2dof, 2dof x dof, 2dof x 2dof)
  double a_error = 0;            // |A_id - A|_F / |A - I|_F
  double b_error = 0;            // |B_id - B|_F / |B|_F
  double m_error = 0;            // |M_id - M|_F / |M|_F
  double a_sampling = 0;         // the same errors expected from sampling alone (one std)
  double b_sampling = 0;
  double m_sampling = 0;
};

struct DynamicsValidation {
  double physics_timestep = 0;   // h (s)
  int steps_per_interval = 0;    // n = dT / h
  std::vector<StepLinearization> steps;  // (T - 1) one per interval, at its first waypoint
  double max_step_error = 0;      // max over steps of step_a_error and step_b_error
  double max_interval_error = 0;  // max over steps of interval_a_error and interval_b_error
  IdentifiedDynamics identified;
  bool ok = false;                // all errors within settings.dynamics_tolerance
};

// H_t against central differences of Robot::EndEffectorPose at q*_t (the position and the
// world-frame rotation vector of R(q + e) R(q - e)^T), and the first-order error of the pose
// observation at q*_t +- probe_sigmas sqrt(lambda) v along each eigenvector v of the predicted
// position covariance: |h(q* + d) - h(q*) - J d| / |J d|, position and rotation separately.
struct ObservationWaypoint {
  double position_jacobian_error = 0;  // |J_p - J_p,fd|_F / |J_p,fd|_F
  double rotation_jacobian_error = 0;  // |J_r - J_r,fd|_F / |J_r,fd|_F
  double position_nonlinearity = 0;    // max over the probes
  double rotation_nonlinearity = 0;
};

struct ObservationValidation {
  std::vector<ObservationWaypoint> waypoints;  // (T)
  double max_jacobian_error = 0;
  double max_nonlinearity = 0;
  bool ok = false;  // within jacobian_tolerance and nonlinearity_tolerance
};

// LQG-MP's state covariance Sigma_t (2dof x 2dof) against the executions' deviations e_r,t =
// waypoint_deviation (2dof) at waypoint t, over the runs that reached it, less the offset o_t
// that a noise-free execution records (the executor tracks backward-difference velocities,
// which differ from the spline's qd* by about h/2 qdd* at the waypoints; LQG-MP's model is the
// deviation from what the executor tracks). The offsets are reported, and stated as a
// disagreement when one exceeds one predicted standard deviation (o^T Sigma^-1 o > 1).
//   covariance_error = |C_t - Sigma_t|_F / |Sigma_t|_F with C_t = mean_r e e^T (about the
//   model's zero mean); its sampling level for a correct model is
//   sqrt((tr(Sigma)^2 + |Sigma|_F^2) / runs) / |Sigma|_F, and the bound is twice that plus
//   covariance_tolerance.
//   nees = mean_r e^T Sigma^-1 e: chi-square with 2dof * runs degrees of freedom over runs for a
//   correct model, 95% band [nees_lower, nees_upper]; the model is flagged when nees is outside
//   the band by more than nees_tolerance * 2dof.
//   mean_mahalanobis = runs * ebar^T Sigma^-1 ebar for the mean deviation ebar: chi-square with
//   2dof degrees of freedom when the model's zero mean holds (bias check).
struct DistributionWaypoint {
  int runs = 0;
  double position_std_predicted = 0;  // sqrt(mean diagonal) of the position block (rad)
  double position_std_empirical = 0;
  double covariance_error = 0;
  double covariance_sampling = 0;
  double covariance_bound = 0;
  double nees = 0;
  double nees_lower = 0;
  double nees_upper = 0;
  double mean_mahalanobis = 0;
  double mean_bound = 0;              // its 99% chi-square quantile
  double offset_position = 0;         // max |position offset| of the noise-free run (rad)
  double offset_velocity = 0;         // max |velocity offset| of the noise-free run (rad/s)
  double offset_mahalanobis = 0;      // o^T Sigma^-1 o of that offset o
  bool ok = false;
};

struct DistributionValidation {
  std::vector<DistributionWaypoint> waypoints;  // (T)
  int waypoints_outside_nees_band = 0;          // statistically inconsistent ones (95% band)
  double max_covariance_error = 0;
  bool ok = false;                              // every waypoint ok
};

// A plan's predicted waypoint risk against the fraction of runs in contact at that waypoint
// (ExecutionRun::colliding_waypoints), with a Clopper-Pearson 95% interval; the model is flagged
// where the prediction is outside the interval by more than risk_tolerance. The same flags from
// CollisionChecker::InCollision(q*_t + deviation) are counted as a cross-check.
struct RiskWaypoint {
  double predicted = 0;
  CollisionRate empirical;
  bool ok = false;
};

struct RiskValidation {
  bool available = false;             // the plan had predicted risks
  std::vector<RiskWaypoint> waypoints;  // (T)
  double predicted_sum = 0;           // sum of waypoint risks (Boole bound of the union)
  double empirical_sum = 0;           // mean number of colliding waypoints per run
  CollisionRate discrete;             // runs in contact at any waypoint
  int checker_mismatches = 0;         // (run, waypoint) flags where the checker disagrees
  bool ok = false;
};

struct ValidationReport {
  std::string scene;
  std::string plan;                    // plan file, when known
  int waypoints = 0;                   // T
  double dt = 0;                       // (s)
  int runs = 0;
  std::uint64_t seed = 0;
  NoiseModel noise;
  LqgSettings lqg;
  ValidationSettings settings;
  DynamicsValidation dynamics;
  ObservationValidation observation;
  DistributionValidation distribution;
  RiskValidation risk;
  CollisionRate continuous_collision_rate;  // of the executions (for reference)
  std::vector<std::string> disagreements;   // one plain sentence per model beyond its bound
  double seconds = 0;
};

// Validates the models along `trajectory` of `robot`'s arm under `noise`: LQG-MP with `lqg`,
// settings.runs executions (Execute, full length, contacts detected but not simulated), and,
// when `predicted_risk` has T entries, the risk calibration (empty: skipped). Throws
// pchekov::Error for bad settings (runs < 30, non-positive fd_step or tolerances) and whatever
// ComputeLqgMp and Execute throw for a bad trajectory or noise model.
ValidationReport ValidateModels(const Robot& robot, const Trajectory& trajectory,
                                const NoiseModel& noise, const LqgSettings& lqg,
                                const std::vector<double>& predicted_risk,
                                const ValidationSettings& settings = {},
                                const Context& context = {});

// The report as JSON (every field above, per-waypoint arrays included).
std::string ValidationToJson(const ValidationReport& report);
// The report as a readable table (one line per waypoint per section, then the verdicts).
std::string ValidationToText(const ValidationReport& report);

// Quantile of the chi-square distribution with k degrees of freedom (Boost.Math's, within a few
// units in the last place). Throws pchekov::Error unless k > 0 and p in (0, 1), and where the
// quantile is not a finite double.
double ChiSquareQuantile(double p, double k);

}  // namespace pchekov
