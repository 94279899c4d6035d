// LQG-MP (van den Berg, Abbeel, Goldberg, IJRR 2011): the distribution of the
// true arm state along a nominal trajectory executed by an LQR controller on a Kalman filter.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "pchekov/noise.h"
#include "pchekov/path.h"
#include "pchekov/robot.h"

namespace pchekov {

// The process noise covariance M (2dof x 2dof) of one interval of dt seconds: per joint i,
// acceleration_psd[i] * [[dt^3/3, dt^2/2], [dt^2/2, dt]] on (dq_i, dqd_i). No validation.
Eigen::MatrixXd ProcessNoiseCovariance(const NoiseModel& noise, double dt);
// The observation noise covariance N (m x m, diagonal): camera_position_std^2 (3 rows),
// camera_orientation_std^2 (3 rows), then encoder_std^2 (dof rows, with encoders). No validation.
Eigen::MatrixXd ObservationNoiseCovariance(const NoiseModel& noise, int dof);

// The controller's rate and LQR cost weights. The filter and controller act once per control
// step: each waypoint interval dT is split into S = ceil(dT / control_period) equal steps (S = 1
// when control_period is 0: once per waypoint interval, as in the paper's LQG-MP). The cost is
// sum_{j < J-1} (xb_j^T Q xb_j + ub_j^T R ub_j) + xb_{J-1}^T Q_f xb_{J-1} over the
// J = (T - 1) S + 1 control steps, with Q = diag(position_weight I, velocity_weight I),
// R = control_weight I and Q_f = final_weight * Q. control_weight must be > 0, the others >= 0.
struct LqgSettings {
  double position_weight = 1.0;  // on joint position deviation (1/rad^2)
  double velocity_weight = 0.1;  // on joint velocity deviation (s^2/rad^2)
  double control_weight = 1e-4;  // on feedback acceleration (s^4/rad^2)
  double final_weight = 10.0;    // multiplies Q at the last waypoint
  double control_period = 0;     // longest control step (s); 0 = one per waypoint interval
};

// S of LqgSettings: the control steps per waypoint interval of dt seconds (>= 1).
int ControlSubsteps(double dt, double control_period);

// The linear deviation model and its LQG-MP solution along a trajectory of T waypoints, at
// J = (T - 1) substeps + 1 control steps j (step j = t substeps is waypoint t; with one substep
// they are the waypoints). States are stacked by kind: xb = [dq (dof); dqd (dof)] (2 dof x 1).
struct LqgResult {
  double dt = 0;                   // waypoint spacing dT (s)
  int substeps = 1;                // control steps per waypoint interval; each lasts dT / substeps
  Eigen::MatrixXd A;               // (2dof x 2dof) [[I, dc I], [0, I]], dc the control step
  Eigen::MatrixXd B;               // (2dof x dof) [[dc^2/2 I], [dc I]]
  Eigen::MatrixXd M;               // (2dof x 2dof) process noise covariance per control step
  Eigen::MatrixXd N;               // (m x m) observation noise covariance
  std::vector<Eigen::MatrixXd> H;  // (J) observation matrices (m x 2dof) at the nominal states
  std::vector<Eigen::MatrixXd> L;  // (J - 1) LQR gains (dof x 2dof): ub_j = L_j xh_j
  std::vector<Eigen::MatrixXd> K;  // (J) Kalman gains (2dof x m); K_0 = 0 (no observation)
  std::vector<Eigen::MatrixXd> P;  // (J) Kalman filter error covariances after the update
  std::vector<Eigen::MatrixXd> R;  // (J) covariances (4dof x 4dof) of [xb_j; xh_j]
  // The closed loop y_j = F_j y_{j-1} + G_j w_j of y_j = [xb_j; xh_j], w_j ~ N(0, diag(M, N)):
  std::vector<Eigen::MatrixXd> F;  // (J) (4dof x 4dof); F[0] empty (no step before step 0)
  std::vector<Eigen::MatrixXd> G;  // (J) (4dof x (2dof + m)); G[0] empty
  Eigen::MatrixXd initial_factor;  // (2dof x 2dof) C0 with C0 C0^T = P[0], the cov of xb_0
  Eigen::MatrixXd noise_factor;    // ((2dof + m) square) W with W W^T = diag(M, N)

  // Waypoints T (0 when empty).
  int size() const { return R.empty() ? 0 : (control_steps() - 1) / substeps + 1; }
  int control_steps() const { return static_cast<int>(R.size()); }
  // Covariance of the true state deviation xb at waypoint t (2dof x 2dof): the top-left block of
  // R at step t substeps.
  Eigen::MatrixXd StateCovariance(int t) const;
  // Its joint-position block (dof x dof), the covariance that the risk estimate integrates over.
  Eigen::MatrixXd PositionCovariance(int t) const;
  // PositionCovariance(t) for every waypoint, in order.
  std::vector<Eigen::MatrixXd> PositionCovariances() const;

  // Cov(y_k, y_j) (4dof x 4dof) between control steps k and j: F_k ... F_{j+1} R_j for k > j,
  // R_k for k = j, Cov(y_j, y_k)^T for k < j. Throws pchekov::Error for a step outside [0, J).
  Eigen::MatrixXd CrossCovariance(int k, int j) const;
  // Cov(xb at waypoint s, xb at waypoint t) (2dof x 2dof): the true-state block of the above.
  Eigen::MatrixXd StateCrossCovariance(int s, int t) const;

  // Standard normal inputs one deviation trajectory takes: 2dof for xb_0, then 2dof + m for
  // the noise w_j of each later step.
  int InputSize() const;
  // One draw of every step's y_j (4dof x J) from the joint Gaussian of the whole motion, from
  // `z` (InputSize() standard normals, e.g. a Monte Carlo or Sobol point): y_0 = [C0 z_0; 0],
  // y_j = F_j y_{j-1} + G_j W z_j. Throws pchekov::Error for a wrong size.
  Eigen::MatrixXd SampleDeviations(const Eigen::Ref<const Eigen::VectorXd>& z) const;
  // The true deviation [dq; dqd] (2dof) of such a draw `y` at `time` (s, clamped to the
  // motion): within step j -> j + 1, s seconds in, the double integrator under the step's
  // feedback u = L_j xh_j, dq_j + s dqd_j + s^2/2 u, plus the conditional mean of the step's
  // process noise m = xb_{j+1} - A xb_j - B u given its end value (cubic Hermite from 0 to m),
  // so that it reaches xb_{j+1} at the step's end (equivalently: the cubic Hermite between
  // xb_j and xb_{j+1}). Throws pchekov::Error for a wrong size.
  Eigen::VectorXd DeviationAt(const Eigen::MatrixXd& y, double time) const;
};

// LQG-MP along `trajectory` (T >= 2 waypoints of robot's arm), at its control steps: H_j from
// the end-effector Jacobian at the nominal q*_j (the waypoint, or Sample(trajectory, j dc)
// between waypoints; zero velocity columns; identity rows for encoders), L_j by the backward
// Riccati recursion, K_j and P_j by the Kalman filter (predict xh- = A xh + B u, update with
// z_j at j >= 1), and R_j = F_j R_{j-1} F_j^T + G_j diag(M, N) G_j^T with
// F_j = [[A, B L], [K H A, A + B L - K H A]], G_j = [[I, 0], [K H, K]], R_0 = diag(Sigma_0, 0).
// The true state at waypoint t is N([q*_t; qd*_t], StateCovariance(t)). Throws pchekov::Error
// for an invalid noise model, negative weights (or control_weight 0), a control_period that is
// negative or not finite, or a trajectory of the wrong shape (T < 2, dt not > 0, sizes). A few
// ms for J <= 50 and 7 dof.
LqgResult ComputeLqgMp(const Robot& robot, const Trajectory& trajectory, const NoiseModel& noise,
                       const LqgSettings& settings = {});

}  // namespace pchekov
