#include "pchekov/lqg.h"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "pchekov/error.h"

namespace pchekov {
namespace {

void CheckWeight(double w, const std::string& field, bool positive) {
  if (!std::isfinite(w) || w < 0 || (positive && w == 0)) {
    throw Error(fmt::format("ComputeLqgMp: field LqgSettings::{} = {:g} must be finite and {} 0",
                            field, w, positive ? ">" : ">="));
  }
}

Eigen::MatrixXd Symmetrized(const Eigen::MatrixXd& X) { return 0.5 * (X + X.transpose()); }

}  // namespace

Eigen::MatrixXd ProcessNoiseCovariance(const NoiseModel& noise, double dt) {
  const int dof = static_cast<int>(noise.acceleration_psd.size());
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(2 * dof, 2 * dof);
  for (int i = 0; i < dof; ++i) {
    const double s = noise.acceleration_psd[i];
    M(i, i) = s * dt * dt * dt / 3;
    M(i, dof + i) = M(dof + i, i) = s * dt * dt / 2;
    M(dof + i, dof + i) = s * dt;
  }
  return M;
}

Eigen::MatrixXd ObservationNoiseCovariance(const NoiseModel& noise, int dof) {
  const int m = noise.observation_size(dof);
  Eigen::VectorXd variance(m);
  variance.head(3).setConstant(noise.camera_position_std * noise.camera_position_std);
  variance.segment(3, 3).setConstant(noise.camera_orientation_std * noise.camera_orientation_std);
  if (m > 6) variance.tail(dof).setConstant(noise.encoder_std * noise.encoder_std);
  return variance.asDiagonal();
}

int ControlSubsteps(double dt, double control_period) {
  if (!(control_period > 0)) return 1;
  return std::max(1, static_cast<int>(std::ceil(dt / control_period - 1e-9)));
}

Eigen::MatrixXd LqgResult::StateCovariance(int t) const {
  if (t < 0 || t >= size()) {
    throw Error(fmt::format("LqgResult::StateCovariance: waypoint {} outside [0, {})", t, size()));
  }
  const Eigen::Index n = A.rows();
  return R[t * substeps].topLeftCorner(n, n);
}

Eigen::MatrixXd LqgResult::PositionCovariance(int t) const {
  if (t < 0 || t >= size()) {
    throw Error(
        fmt::format("LqgResult::PositionCovariance: waypoint {} outside [0, {})", t, size()));
  }
  const Eigen::Index dof = B.cols();
  return R[t * substeps].topLeftCorner(dof, dof);
}

std::vector<Eigen::MatrixXd> LqgResult::PositionCovariances() const {
  std::vector<Eigen::MatrixXd> out;
  for (int t = 0; t < size(); ++t) out.push_back(PositionCovariance(t));
  return out;
}

LqgResult ComputeLqgMp(const Robot& robot, const Trajectory& trajectory, const NoiseModel& noise,
                       const LqgSettings& settings) {
  const int dof = robot.dof();
  noise.Validate(dof, "ComputeLqgMp");
  CheckWeight(settings.position_weight, "position_weight", false);
  CheckWeight(settings.velocity_weight, "velocity_weight", false);
  CheckWeight(settings.control_weight, "control_weight", true);
  CheckWeight(settings.final_weight, "final_weight", false);
  CheckWeight(settings.control_period, "control_period", false);
  CheckTrajectory(trajectory, dof, "ComputeLqgMp");

  const int n = 2 * dof;
  const int m = noise.observation_size(dof);
  const int substeps = ControlSubsteps(trajectory.dt, settings.control_period);
  const int J = (trajectory.size() - 1) * substeps + 1;  // control steps
  const double dt = trajectory.dt / substeps;            // control step
  const Eigen::MatrixXd I_dof = Eigen::MatrixXd::Identity(dof, dof);
  const Eigen::MatrixXd I_n = Eigen::MatrixXd::Identity(n, n);

  LqgResult out;
  out.dt = trajectory.dt;
  out.substeps = substeps;
  // double integrator per joint: [[I, dt I], [0, I]], [[dt^2/2 I], [dt I]]
  out.A = I_n;
  out.A.topRightCorner(dof, dof) = dt * I_dof;
  out.B.resize(n, dof);
  out.B << 0.5 * dt * dt * I_dof, dt * I_dof;
  out.M = ProcessNoiseCovariance(noise, dt);
  out.N = ObservationNoiseCovariance(noise, dof);
  const Eigen::MatrixXd& A = out.A;
  const Eigen::MatrixXd& B = out.B;

  // observation matrices at the nominal configurations: end-effector jacobian on the position
  // columns, encoders below
  DataPtr data = robot.MakeData();
  out.H.reserve(J);
  for (int t = 0; t < J; ++t) {
    const Eigen::VectorXd q =
        t % substeps == 0 ? trajectory.q[t / substeps] : Sample(trajectory, t * dt).q;
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(m, n);
    H.topLeftCorner(6, dof) = robot.EndEffectorJacobian(data.get(), q);
    if (m > 6) H.bottomLeftCorner(dof, dof) = I_dof;
    out.H.push_back(std::move(H));
  }

  // lqr: backward riccati recursion from the final cost
  Eigen::VectorXd q_diag(n);
  q_diag << Eigen::VectorXd::Constant(dof, settings.position_weight),
      Eigen::VectorXd::Constant(dof, settings.velocity_weight);
  const Eigen::MatrixXd Q = q_diag.asDiagonal();
  const Eigen::MatrixXd Rc = settings.control_weight * I_dof;
  Eigen::MatrixXd S = settings.final_weight * Q;
  out.L.assign(J - 1, Eigen::MatrixXd());
  for (int t = J - 2; t >= 0; --t) {
    const Eigen::MatrixXd BtS = B.transpose() * S;
    out.L[t] = -(Rc + BtS * B).ldlt().solve(BtS * A);
    S = Symmetrized(Q + A.transpose() * S * (A + B * out.L[t]));
  }

  // kalman filter: error covariance after each update (no observation at step 0)
  Eigen::VectorXd sigma0(n);
  sigma0 << noise.initial_position_std.array().square().matrix(),
      noise.initial_velocity_std.array().square().matrix();
  out.P.reserve(J);
  out.K.reserve(J);
  out.P.push_back(sigma0.asDiagonal());
  out.K.push_back(Eigen::MatrixXd::Zero(n, m));
  for (int t = 1; t < J; ++t) {
    const Eigen::MatrixXd& H = out.H[t];
    const Eigen::MatrixXd P_prior = Symmetrized(A * out.P[t - 1] * A.transpose() + out.M);
    const Eigen::MatrixXd S_innov = H * P_prior * H.transpose() + out.N;  // (m x m)
    // K = P- H^T S^-1, solved as S K^T = H P-
    const Eigen::MatrixXd K = S_innov.ldlt().solve(H * P_prior).transpose();
    // joseph form keeps P symmetric positive semi-definite
    const Eigen::MatrixXd IKH = I_n - K * H;
    out.P.push_back(Symmetrized(IKH * P_prior * IKH.transpose() + K * out.N * K.transpose()));
    out.K.push_back(K);
  }

  // lqg-mp: covariance of [xb; xh] through the closed loop
  Eigen::MatrixXd R0 = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  R0.topLeftCorner(n, n) = out.P[0];
  out.R.reserve(J);
  out.R.push_back(R0);
  Eigen::MatrixXd noise_cov = Eigen::MatrixXd::Zero(n + m, n + m);  // diag(M, N)
  noise_cov.topLeftCorner(n, n) = out.M;
  noise_cov.bottomRightCorner(m, m) = out.N;
  for (int t = 1; t < J; ++t) {
    const Eigen::MatrixXd& K = out.K[t];
    const Eigen::MatrixXd KHA = K * out.H[t] * A;
    const Eigen::MatrixXd BL = B * out.L[t - 1];
    Eigen::MatrixXd F(2 * n, 2 * n);
    F << A, BL, KHA, A + BL - KHA;
    Eigen::MatrixXd G = Eigen::MatrixXd::Zero(2 * n, n + m);
    G.topLeftCorner(n, n) = I_n;
    G.bottomLeftCorner(n, n) = K * out.H[t];
    G.bottomRightCorner(n, m) = K;
    out.R.push_back(
        Symmetrized(F * out.R[t - 1] * F.transpose() + G * noise_cov * G.transpose()));
  }

  double max_std = 0;
  for (int t = 0; t < J; ++t) {
    max_std = std::max(max_std, out.R[t].diagonal().head(dof).cwiseSqrt().maxCoeff());
  }
  spdlog::debug(
      "LQG-MP: {} waypoints, {} control steps of {:.3f} s, {} observations, max joint "
      "position std {:.4f} rad",
      trajectory.size(), J, dt, m, max_std);
  return out;
}

}  // namespace pchekov
