#include "pchekov/lqg.h"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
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

// a factor C with C C^T = X for a symmetric positive semi-definite X; rounding-level negative
// eigenvalues count as 0
Eigen::MatrixXd SquareRootFactor(const Eigen::MatrixXd& X) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(Symmetrized(X));
  const Eigen::VectorXd root = eigen.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return eigen.eigenvectors() * root.asDiagonal();
}

void CheckStep(int j, int steps, const char* caller) {
  if (j < 0 || j >= steps) {
    throw Error(fmt::format("LqgResult::{}: control step {} outside [0, {})", caller, j, steps));
  }
}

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

Eigen::MatrixXd LqgResult::CrossCovariance(int k, int j) const {
  CheckStep(k, control_steps(), "CrossCovariance");
  CheckStep(j, control_steps(), "CrossCovariance");
  if (k < j) return CrossCovariance(j, k).transpose();
  Eigen::MatrixXd C = R[j];
  for (int i = j + 1; i <= k; ++i) C = F[i] * C;
  return C;
}

Eigen::MatrixXd LqgResult::StateCrossCovariance(int s, int t) const {
  if (s < 0 || s >= size() || t < 0 || t >= size()) {
    throw Error(fmt::format(
        "LqgResult::StateCrossCovariance: waypoints {} and {} must be in [0, {})", s, t, size()));
  }
  const Eigen::Index n = A.rows();
  return CrossCovariance(s * substeps, t * substeps).topLeftCorner(n, n);
}

int LqgResult::InputSize() const {
  const int n = static_cast<int>(A.rows());
  return n + (control_steps() - 1) * static_cast<int>(noise_factor.rows());
}

Eigen::MatrixXd LqgResult::SampleDeviations(const Eigen::Ref<const Eigen::VectorXd>& z) const {
  if (z.size() != InputSize()) {
    throw Error(
        fmt::format("LqgResult::SampleDeviations: z must have InputSize() = {} entries, got {}",
                    InputSize(), z.size()));
  }
  const Eigen::Index n = A.rows(), w = noise_factor.rows();
  const int J = control_steps();
  Eigen::MatrixXd y = Eigen::MatrixXd::Zero(2 * n, J);
  y.col(0).head(n).noalias() = initial_factor * z.head(n);
  for (int j = 1; j < J; ++j) {
    y.col(j).noalias() = F[j] * y.col(j - 1);
    y.col(j).noalias() += G[j] * (noise_factor * z.segment(n + (j - 1) * w, w));
  }
  return y;
}

Eigen::VectorXd LqgResult::DeviationAt(const Eigen::MatrixXd& y, double time) const {
  const Eigen::Index n = A.rows(), dof = B.cols();
  const int J = control_steps();
  if (y.rows() != 2 * n || y.cols() != J) {
    throw Error(
        fmt::format("LqgResult::DeviationAt: y must be {} x {} (SampleDeviations), got {} x {}",
                    2 * n, J, y.rows(), y.cols()));
  }
  if (J == 1) return y.col(0).head(n);
  const double dc = dt / substeps;  // control step (s)
  const int j = std::clamp(static_cast<int>(std::floor(time / dc)), 0, J - 2);
  const double s = std::clamp(time - j * dc, 0.0, dc);
  const Eigen::VectorXd xb = y.col(j).head(n);
  const Eigen::VectorXd u = L[j] * y.col(j).tail(n);
  const Eigen::VectorXd m = y.col(j + 1).head(n) - A * xb - B * u;  // the step's process noise
  // cubic hermite basis from 0 to (m_pos, m_vel) over the step, and its derivative
  const double r = s / dc;
  const double h01 = r * r * (3 - 2 * r), h11 = dc * r * r * (r - 1);
  const double d01 = 6 * r * (1 - r) / dc, d11 = r * (3 * r - 2);
  Eigen::VectorXd out(n);
  out.head(dof) =
      xb.head(dof) + s * xb.tail(dof) + 0.5 * s * s * u + h01 * m.head(dof) + h11 * m.tail(dof);
  out.tail(dof) = xb.tail(dof) + s * u + d01 * m.head(dof) + d11 * m.tail(dof);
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
  out.F.assign(1, Eigen::MatrixXd());
  out.G.assign(1, Eigen::MatrixXd());
  Eigen::MatrixXd noise_cov = Eigen::MatrixXd::Zero(n + m, n + m);  // diag(M, N)
  noise_cov.topLeftCorner(n, n) = out.M;
  noise_cov.bottomRightCorner(m, m) = out.N;
  out.initial_factor = SquareRootFactor(out.P[0]);
  out.noise_factor = SquareRootFactor(noise_cov);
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
    out.F.push_back(std::move(F));
    out.G.push_back(std::move(G));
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
