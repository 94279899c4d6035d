#include "pchekov/lqg.h"

#include <gtest/gtest.h>
#include <spdlog/fmt/fmt.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <limits>
#include <random>

#include "pchekov/error.h"
#include "test_util.h"

namespace pchekov {
namespace {

using test::ProbeArmXml;
using test::SourcePath;
using test::TempFile;

// the inline 7-joint probe arm (no obstacles)
const Robot& ProbeArm() {
  static const TempFile file(ProbeArmXml("type=\"sphere\" size=\"0.02\"", ""));
  static const Robot robot = Robot::Load(file.path());
  return robot;
}

// a T-waypoint trajectory between two generic (non-singular) configurations of the probe arm
Trajectory ProbeTrajectory(int T, double dt) {
  Eigen::VectorXd a(7), b(7);
  a << 0.3, -0.4, 0.5, 0.8, -0.6, 0.7, 0.2;
  b << -0.5, 0.3, -0.4, 1.2, 0.5, -0.3, -0.6;
  return TimeParameterize(Resample({a, b}, T), dt);
}

double RelativeError(const Eigen::MatrixXd& actual, const Eigen::MatrixXd& expected) {
  return (actual - expected).norm() / std::max(expected.norm(), 1e-300);
}

// standard normal samples shaped by a square root of a covariance
class GaussianSampler {
 public:
  explicit GaussianSampler(std::uint64_t seed) : rng_(seed) {}
  Eigen::VectorXd Standard(int n) {
    Eigen::VectorXd v(n);
    for (int i = 0; i < n; ++i) v[i] = normal_(rng_);
    return v;
  }

 private:
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_;
};

// lower-triangular L with L L^T = C for a positive semi-definite C (eigen basis, no pivoting
// trouble for singular C)
Eigen::MatrixXd SquareRoot(const Eigen::MatrixXd& C) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(C);
  return eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
}

// --- the model matrices --------------------------------------------------------------------

TEST(LqgModel, DoubleIntegratorAndNoiseMatrices) {
  const Robot& robot = ProbeArm();
  const double dt = 0.25;
  NoiseModel noise = NoiseModel::Default(7);
  noise.acceleration_psd << 1, 2, 3, 4, 5, 6, 7;
  noise.encoder_std = 0.002;
  const LqgResult lqg = ComputeLqgMp(robot, ProbeTrajectory(5, dt), noise);
  ASSERT_EQ(lqg.size(), 5);
  EXPECT_EQ(lqg.dt, dt);
  ASSERT_EQ(lqg.A.rows(), 14);
  ASSERT_EQ(lqg.B.cols(), 7);
  ASSERT_EQ(lqg.N.rows(), 13);
  for (int i = 0; i < 7; ++i) {
    // per-joint blocks on (dq_i, dqd_i), zero elsewhere
    const int p = i, v = 7 + i;
    EXPECT_EQ(lqg.A(p, p), 1);
    EXPECT_EQ(lqg.A(p, v), dt);
    EXPECT_EQ(lqg.A(v, v), 1);
    EXPECT_EQ(lqg.A(v, p), 0);
    EXPECT_DOUBLE_EQ(lqg.B(p, i), dt * dt / 2);
    EXPECT_DOUBLE_EQ(lqg.B(v, i), dt);
    const double s = noise.acceleration_psd[i];
    EXPECT_DOUBLE_EQ(lqg.M(p, p), s * dt * dt * dt / 3);
    EXPECT_DOUBLE_EQ(lqg.M(p, v), s * dt * dt / 2);
    EXPECT_DOUBLE_EQ(lqg.M(v, p), s * dt * dt / 2);
    EXPECT_DOUBLE_EQ(lqg.M(v, v), s * dt);
  }
  EXPECT_EQ(lqg.A.cwiseAbs().sum(), 14 + 7 * dt);
  EXPECT_NEAR(lqg.B.cwiseAbs().sum(), 7 * (dt * dt / 2 + dt), 1e-12);
  EXPECT_NEAR(lqg.M.cwiseAbs().sum(), 28 * (dt * dt * dt / 3 + dt * dt + dt), 1e-12);
  Eigen::VectorXd n_diag(13);
  const double cp = noise.camera_position_std, co = noise.camera_orientation_std;
  const double ce = noise.encoder_std;
  n_diag << cp * cp, cp * cp, cp * cp, co * co, co * co, co * co,
      Eigen::VectorXd::Constant(7, ce * ce);
  EXPECT_LT(RelativeError(lqg.N, Eigen::MatrixXd(n_diag.asDiagonal())), 1e-12);
}

// M is the covariance that continuous white acceleration noise of density psd adds over dt: a
// fine-step simulation of one joint (steps h, acceleration N(0, psd / h)) reproduces it
TEST(LqgModel, ProcessNoiseMatchesFineStepSimulation) {
  NoiseModel noise = NoiseModel::Default(1);
  noise.acceleration_psd[0] = 0.5;
  const double dt = 0.2;
  const Eigen::MatrixXd M = ProcessNoiseCovariance(noise, dt);
  const int steps = 200, samples = 20000;
  const double h = dt / steps;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal(0.0, std::sqrt(noise.acceleration_psd[0] / h));
  Eigen::Matrix2d sum = Eigen::Matrix2d::Zero();
  for (int s = 0; s < samples; ++s) {
    double q = 0, qd = 0;
    // semi-implicit euler, as in the physics
    for (int k = 0; k < steps; ++k) {
      qd += h * normal(rng);
      q += h * qd;
    }
    const Eigen::Vector2d x(q, qd);
    sum += x * x.transpose();
  }
  const Eigen::Matrix2d empirical = sum / samples;
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 2; ++j) {
      // standard error of a covariance entry: sqrt((C_ii C_jj + C_ij^2) / n)
      const double se = std::sqrt((M(i, i) * M(j, j) + M(i, j) * M(i, j)) / samples);
      EXPECT_NEAR(empirical(i, j), M(i, j), 4 * se + 1e-2 * std::abs(M(i, j)))
          << "entry " << i << "," << j;
    }
  }
}

TEST(LqgModel, ObservationMatrixIsJacobianWithEncoderRows) {
  const Robot& robot = ProbeArm();
  const Trajectory traj = ProbeTrajectory(6, 0.2);
  NoiseModel noise = NoiseModel::Default(7);
  noise.encoder_std = 0;
  const LqgResult camera = ComputeLqgMp(robot, traj, noise);
  noise.encoder_std = 0.001;
  const LqgResult encoders = ComputeLqgMp(robot, traj, noise);
  DataPtr d = robot.MakeData();
  for (int t = 0; t < traj.size(); ++t) {
    ASSERT_EQ(camera.H[t].rows(), 6);
    ASSERT_EQ(camera.H[t].cols(), 14);
    ASSERT_EQ(encoders.H[t].rows(), 13);
    // position columns: central differences of the site pose (independent of mj_jacSite)
    const double eps = 1e-6;
    for (int i = 0; i < 7; ++i) {
      Eigen::VectorXd qp = traj.q[t], qm = traj.q[t];
      qp[i] += eps;
      qm[i] -= eps;
      const Eigen::Isometry3d Xp = robot.EndEffectorPose(d.get(), qp);
      const Eigen::Isometry3d Xm = robot.EndEffectorPose(d.get(), qm);
      const Eigen::Vector3d dp = (Xp.translation() - Xm.translation()) / (2 * eps);
      const Eigen::AngleAxisd rot(Xp.linear() * Xm.linear().transpose());
      const Eigen::Vector3d dr = rot.angle() * rot.axis() / (2 * eps);
      EXPECT_LT((camera.H[t].block<3, 1>(0, i) - dp).norm(), 1e-6) << "t " << t << " joint " << i;
      EXPECT_LT((camera.H[t].block<3, 1>(3, i) - dr).norm(), 1e-6) << "t " << t << " joint " << i;
    }
    EXPECT_EQ(camera.H[t].rightCols(7).cwiseAbs().maxCoeff(), 0);  // velocity columns
    EXPECT_EQ(encoders.H[t].topRows(6), camera.H[t]);
    EXPECT_EQ(encoders.H[t].bottomLeftCorner(7, 7), Eigen::MatrixXd::Identity(7, 7));
    EXPECT_EQ(encoders.H[t].bottomRightCorner(7, 7).cwiseAbs().maxCoeff(), 0);
  }
}

// --- lqr -----------------------------------------------------------------------------------

// The finite-horizon lqr as one least-squares problem over the stacked controls from waypoint
// t0: x = Phi x_t0 + Gamma u; the optimal u is linear in x_t0 and its first block is L_t0 x_t0.
Eigen::MatrixXd BatchLqrGain(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                             const LqgSettings& s, int T, int t0) {
  const int n = static_cast<int>(A.rows()), dof = static_cast<int>(B.cols());
  const int steps = T - 1 - t0;  // controls u_t0 .. u_{T-2}; states x_t0 .. x_{T-1}
  Eigen::MatrixXd Phi = Eigen::MatrixXd::Zero(n * (steps + 1), n);
  Eigen::MatrixXd Gamma = Eigen::MatrixXd::Zero(n * (steps + 1), dof * steps);
  Eigen::MatrixXd power = Eigen::MatrixXd::Identity(n, n);
  for (int k = 0; k <= steps; ++k) {
    Phi.middleRows(k * n, n) = power;
    power = A * power;
  }
  for (int k = 1; k <= steps; ++k) {
    for (int j = 0; j < k; ++j) {
      Gamma.block(k * n, j * dof, n, dof) = Phi.middleRows((k - 1 - j) * n, n) * B;
    }
  }
  Eigen::VectorXd qbar(n * (steps + 1));
  for (int k = 0; k <= steps; ++k) {
    const double scale = k == steps ? s.final_weight : 1.0;
    qbar.segment(k * n, n) << Eigen::VectorXd::Constant(dof, scale * s.position_weight),
        Eigen::VectorXd::Constant(dof, scale * s.velocity_weight);
  }
  const Eigen::MatrixXd H = Gamma.transpose() * qbar.asDiagonal() * Gamma +
                            s.control_weight * Eigen::MatrixXd::Identity(dof * steps, dof * steps);
  const Eigen::MatrixXd gain = -H.ldlt().solve(Gamma.transpose() * qbar.asDiagonal() * Phi);
  return gain.topRows(dof);
}

TEST(LqgLqr, GainsMatchBatchLeastSquaresSolution) {
  const Robot& robot = ProbeArm();
  LqgSettings settings;
  settings.position_weight = 2.0;
  settings.velocity_weight = 0.3;
  settings.control_weight = 1e-3;
  settings.final_weight = 5.0;
  const int T = 12;
  const LqgResult lqg = ComputeLqgMp(robot, ProbeTrajectory(T, 0.15), NoiseModel::Default(7),
                                     settings);
  ASSERT_EQ(static_cast<int>(lqg.L.size()), T - 1);
  for (int t0 : {0, 1, 5, T - 2}) {
    const Eigen::MatrixXd expected = BatchLqrGain(lqg.A, lqg.B, settings, T, t0);
    ASSERT_EQ(lqg.L[t0].rows(), 7);
    ASSERT_EQ(lqg.L[t0].cols(), 14);
    EXPECT_LT(RelativeError(lqg.L[t0], expected), 1e-7) << "L_" << t0;
  }
}

// Far from the end, the gain is the infinite-horizon one: the cost-to-go P of the policy L
// (Lyapunov equation P = Q + L^T R L + Acl^T P Acl) makes L greedy again (policy iteration's
// fixed point), which only holds for the DARE solution.
TEST(LqgLqr, LongHorizonGainIsTheDareFixedPoint) {
  const Robot& robot = ProbeArm();
  const LqgSettings settings;
  const LqgResult lqg = ComputeLqgMp(robot, ProbeTrajectory(50, 0.2), NoiseModel::Default(7));
  const Eigen::MatrixXd& L = lqg.L[0];
  const Eigen::MatrixXd Acl = lqg.A + lqg.B * L;
  const Eigen::EigenSolver<Eigen::MatrixXd> eig(Acl);
  EXPECT_LT(eig.eigenvalues().cwiseAbs().maxCoeff(), 1.0);  // stable closed loop
  Eigen::VectorXd q_diag(14);
  q_diag << Eigen::VectorXd::Constant(7, settings.position_weight),
      Eigen::VectorXd::Constant(7, settings.velocity_weight);
  const Eigen::MatrixXd Q = q_diag.asDiagonal();
  const Eigen::MatrixXd R = settings.control_weight * Eigen::MatrixXd::Identity(7, 7);
  Eigen::MatrixXd P = Q;
  for (int k = 0; k < 5000; ++k) P = Q + L.transpose() * R * L + Acl.transpose() * P * Acl;
  const Eigen::MatrixXd greedy = -(R + lqg.B.transpose() * P * lqg.B)
                                      .ldlt()
                                      .solve(lqg.B.transpose() * P * lqg.A);
  EXPECT_LT(RelativeError(L, greedy), 1e-8);
  // and the gain acts on each joint alone (block structure of the decoupled joints)
  for (int i = 0; i < 7; ++i) {
    for (int j = 0; j < 14; ++j) {
      if (j != i && j != 7 + i) {
        EXPECT_NEAR(L(i, j), 0, 1e-9 * L.norm());
      }
    }
  }
}

// --- kalman filter -------------------------------------------------------------------------

// P_t and K_t against the information form of the filter: P^-1 = (A P A^T + M)^-1 + H^T N^-1 H,
// K = P H^T N^-1 (algebraically equal to the covariance form, computed differently)
TEST(LqgKalman, MatchesInformationFormRecursion) {
  const Robot& robot = ProbeArm();
  for (double encoder_std : {0.0, 0.003}) {
    NoiseModel noise = NoiseModel::Default(7);
    noise.encoder_std = encoder_std;
    const int T = 20;
    const LqgResult lqg = ComputeLqgMp(robot, ProbeTrajectory(T, 0.2), noise);
    const int m = noise.observation_size(7);
    ASSERT_EQ(static_cast<int>(lqg.K.size()), T);
    ASSERT_EQ(static_cast<int>(lqg.P.size()), T);
    EXPECT_EQ(lqg.K[0], Eigen::MatrixXd::Zero(14, m));
    Eigen::VectorXd sigma0(14);
    sigma0 << noise.initial_position_std.array().square().matrix(),
        noise.initial_velocity_std.array().square().matrix();
    Eigen::MatrixXd P = sigma0.asDiagonal();
    EXPECT_LT(RelativeError(lqg.P[0], P), 1e-14);
    const Eigen::MatrixXd Ninv = lqg.N.inverse();
    for (int t = 1; t < T; ++t) {
      const Eigen::MatrixXd prior = lqg.A * P * lqg.A.transpose() + lqg.M;
      P = (prior.inverse() + lqg.H[t].transpose() * Ninv * lqg.H[t]).inverse();
      const Eigen::MatrixXd K = P * lqg.H[t].transpose() * Ninv;
      EXPECT_LT(RelativeError(lqg.P[t], P), 1e-7) << "P_" << t << " encoders " << encoder_std;
      EXPECT_LT(RelativeError(lqg.K[t], K), 1e-7) << "K_" << t << " encoders " << encoder_std;
    }
  }
}

// --- lqg-mp covariances --------------------------------------------------------------------

// the linear closed loop simulated on its own: the true deviation, noisy observations, the
// Kalman filter and the LQR with the returned gains, at every control step ([xb; xh] per column)
std::vector<Eigen::MatrixXd> SimulateClosedLoop(const LqgResult& lqg, int count,
                                                std::uint64_t seed) {
  const int n = 14, m = static_cast<int>(lqg.N.rows()), J = lqg.control_steps();
  const Eigen::MatrixXd sqrt_m = SquareRoot(lqg.M), sqrt_n = SquareRoot(lqg.N);
  const Eigen::MatrixXd sqrt_r0 = SquareRoot(lqg.R[0].topLeftCorner(n, n));
  GaussianSampler gauss(seed);
  std::vector<Eigen::MatrixXd> out;
  for (int s = 0; s < count; ++s) {
    Eigen::MatrixXd y(2 * n, J);
    Eigen::VectorXd x = sqrt_r0 * gauss.Standard(n), xh = Eigen::VectorXd::Zero(n);
    for (int t = 0; t < J; ++t) {
      if (t > 0) {
        const Eigen::VectorXd u = lqg.L[t - 1] * xh;
        x = lqg.A * x + lqg.B * u + sqrt_m * gauss.Standard(n);
        const Eigen::VectorXd z = lqg.H[t] * x + sqrt_n * gauss.Standard(m);
        const Eigen::VectorXd prior = lqg.A * xh + lqg.B * u;
        xh = prior + lqg.K[t] * (z - lqg.H[t] * prior);
      }
      y.col(t) << x, xh;
    }
    out.push_back(std::move(y));
  }
  return out;
}

// Brute-force Monte Carlo of the linear closed loop (true deviation, noisy observations, the
// Kalman filter and the LQR with the returned gains) against R_t, entry by entry within
// sampling error.
void ExpectCovarianceMatchesMonteCarlo(const NoiseModel& noise, std::uint64_t seed) {
  const Robot& robot = ProbeArm();
  const int T = 15;
  const LqgResult lqg = ComputeLqgMp(robot, ProbeTrajectory(T, 0.2), noise);
  const int n = 14;
  const int samples = 20000;
  std::vector<Eigen::MatrixXd> sum(T, Eigen::MatrixXd::Zero(2 * n, 2 * n));
  for (const Eigen::MatrixXd& y : SimulateClosedLoop(lqg, samples, seed)) {
    for (int t = 0; t < T; ++t) sum[t].selfadjointView<Eigen::Lower>().rankUpdate(y.col(t));
  }
  for (int t = 0; t < T; ++t) {
    const Eigen::MatrixXd empirical =
        Eigen::MatrixXd(sum[t].selfadjointView<Eigen::Lower>()) / samples;
    const Eigen::MatrixXd& R = lqg.R[t];
    for (int i = 0; i < 2 * n; ++i) {
      for (int j = 0; j <= i; ++j) {
        // standard error of a sample covariance entry: sqrt((R_ii R_jj + R_ij^2) / n)
        const double se = std::sqrt((R(i, i) * R(j, j) + R(i, j) * R(i, j)) / samples);
        ASSERT_LE(std::abs(empirical(i, j) - R(i, j)), 5.5 * se + 1e-15)
            << "t " << t << " entry " << i << "," << j << ": empirical " << empirical(i, j)
            << " predicted " << R(i, j);
      }
    }
    // the state block as a whole: relative frobenius error of a 20000-sample covariance
    EXPECT_LT(RelativeError(empirical.topLeftCorner(n, n), lqg.StateCovariance(t)), 0.05)
        << "t " << t;
  }
}

TEST(LqgMp, CovarianceMatchesMonteCarloOfClosedLoop) {
  NoiseModel noise = NoiseModel::Default(7);
  // a larger initial uncertainty so that the transient matters, distinct values per joint
  noise.initial_position_std << 0.02, 0.01, 0.03, 0.015, 0.01, 0.02, 0.025;
  noise.initial_velocity_std << 0.01, 0.02, 0.01, 0.03, 0.02, 0.01, 0.02;
  ExpectCovarianceMatchesMonteCarlo(noise, 12345);
}

TEST(LqgMp, CovarianceMatchesMonteCarloOfClosedLoopCameraOnly) {
  NoiseModel noise = NoiseModel::Default(7);
  noise.encoder_std = 0;
  noise.acceleration_psd << 1e-3, 2e-3, 5e-4, 1e-3, 3e-3, 1e-3, 2e-3;
  ExpectCovarianceMatchesMonteCarlo(noise, 54321);
}

// With the optimal filter, the estimation error xb - xh has covariance P_t and is orthogonal
// to the estimate: E[xb xh^T] = E[xh xh^T].
TEST(LqgMp, ErrorBlockIsKalmanCovarianceAndOrthogonalToEstimate) {
  const Robot& robot = ProbeArm();
  const LqgResult lqg = ComputeLqgMp(robot, ProbeTrajectory(25, 0.2), NoiseModel::Default(7));
  const int n = 14;
  Eigen::MatrixXd D(n, 2 * n);
  D << Eigen::MatrixXd::Identity(n, n), -Eigen::MatrixXd::Identity(n, n);
  for (int t = 0; t < lqg.size(); ++t) {
    EXPECT_LT(RelativeError(D * lqg.R[t] * D.transpose(), lqg.P[t]), 1e-8) << "t " << t;
    const Eigen::MatrixXd cross = lqg.R[t].topRightCorner(n, n);
    const Eigen::MatrixXd estimate = lqg.R[t].bottomRightCorner(n, n);
    EXPECT_LE((cross - estimate).norm(), 1e-8 * lqg.R[t].norm()) << "t " << t;
  }
}

TEST(LqgMp, CovariancesAreSymmetricPositiveSemiDefinite) {
  const Robot& robot = ProbeArm();
  NoiseModel noise = NoiseModel::Default(7);
  for (double encoder_std : {0.0, 0.002}) {
    noise.encoder_std = encoder_std;
    const LqgResult lqg = ComputeLqgMp(robot, ProbeTrajectory(30, 0.1), noise);
    const std::vector<Eigen::MatrixXd> positions = lqg.PositionCovariances();
    ASSERT_EQ(positions.size(), static_cast<size_t>(lqg.size()));
    for (int t = 0; t < lqg.size(); ++t) {
      for (const Eigen::MatrixXd* C : {&lqg.R[t], &lqg.P[t]}) {
        EXPECT_EQ(*C, C->transpose()) << "t " << t;
        const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(*C);
        EXPECT_GE(eig.eigenvalues().minCoeff(), -1e-12 * eig.eigenvalues().maxCoeff()) << "t " << t;
      }
      const Eigen::MatrixXd S = lqg.StateCovariance(t);
      const Eigen::MatrixXd Sq = lqg.PositionCovariance(t);
      ASSERT_EQ(S.rows(), 14);
      ASSERT_EQ(Sq.rows(), 7);
      EXPECT_EQ(S, lqg.R[t].topLeftCorner(14, 14));
      EXPECT_EQ(Sq, S.topLeftCorner(7, 7));
      EXPECT_EQ(positions[t], Sq);
      EXPECT_GT(Sq.diagonal().minCoeff(), 0);
    }
    // at t = 0 the state is the initial distribution
    EXPECT_EQ(lqg.PositionCovariance(0).diagonal(),
              noise.initial_position_std.array().square().matrix());
  }
}

TEST(LqgMp, ZeroNoiseGivesZeroCovariance) {
  const Robot& robot = ProbeArm();
  NoiseModel noise = NoiseModel::Default(7);
  noise.initial_position_std.setZero();
  noise.initial_velocity_std.setZero();
  noise.acceleration_psd.setZero();
  const LqgResult lqg = ComputeLqgMp(robot, ProbeTrajectory(10, 0.2), noise);
  for (int t = 0; t < lqg.size(); ++t) {
    // an exact prior makes the filter ignore the camera (K = 0): nothing is uncertain
    EXPECT_EQ(lqg.P[t].norm(), 0) << "t " << t;
    EXPECT_EQ(lqg.StateCovariance(t).norm(), 0) << "t " << t;
  }
}

// extra observations only add information: the filter's error covariance P_t shrinks (in the
// positive semi-definite order) with encoders; the camera alone leaves the arm's self-motion
// direction unobserved, so its position uncertainty drifts above the encoder case
TEST(LqgMp, EncodersReduceEstimationError) {
  const Robot& robot = ProbeArm();
  const Trajectory traj = ProbeTrajectory(20, 0.2);
  NoiseModel noise = NoiseModel::Default(7);
  noise.encoder_std = 0;
  const LqgResult camera = ComputeLqgMp(robot, traj, noise);
  noise.encoder_std = 0.002;
  const LqgResult both = ComputeLqgMp(robot, traj, noise);
  for (int t = 1; t < traj.size(); ++t) {
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(camera.P[t] - both.P[t]);
    EXPECT_GE(eig.eigenvalues().minCoeff(), -1e-12 * camera.P[t].norm()) << "t " << t;
  }
  const int last = traj.size() - 1;
  EXPECT_GT(camera.PositionCovariance(last).trace(), both.PositionCovariance(last).trace());
}

// --- validation ----------------------------------------------------------------------------

// runs `f`, which must throw pchekov::Error whose message contains every one of `words`
template <typename F>
void ExpectErrorNaming(F f, std::initializer_list<std::string> words) {
  try {
    f();
    ADD_FAILURE() << "no pchekov::Error thrown";
  } catch (const Error& e) {
    const std::string message = e.what();
    for (const std::string& w : words) EXPECT_NE(message.find(w), std::string::npos) << message;
  }
}

TEST(LqgValidate, DefaultIsValidAndDocumented) {
  const NoiseModel noise = NoiseModel::Default(7);
  EXPECT_NO_THROW(noise.Validate(7));
  EXPECT_EQ(noise.observation_size(7), 13);
  ASSERT_EQ(noise.initial_position_std.size(), 7);
  ASSERT_EQ(noise.initial_velocity_std.size(), 7);
  ASSERT_EQ(noise.acceleration_psd.size(), 7);
  // the calibrated values documented in lqg.h and docs/algorithms.md
  EXPECT_EQ(noise.initial_position_std, Eigen::VectorXd::Constant(7, 0.0125));
  EXPECT_EQ(noise.initial_velocity_std, Eigen::VectorXd::Constant(7, 0.0125));
  EXPECT_EQ(noise.acceleration_psd, Eigen::VectorXd::Constant(7, 7.8125e-4));
  EXPECT_EQ(noise.camera_position_std, 0.0125);
  EXPECT_EQ(noise.camera_orientation_std, 0.0625);
  EXPECT_EQ(noise.encoder_std, 0.025);
  ExpectErrorNaming([] { NoiseModel::Default(0); }, {"NoiseModel::Default", "dof"});
}

TEST(LqgValidate, ErrorsNameTheFieldAndValue) {
  const NoiseModel ok = NoiseModel::Default(7);
  {
    NoiseModel n = ok;
    n.initial_position_std.resize(6);
    ExpectErrorNaming([&] { n.Validate(7); }, {"initial_position_std", "6", "7"});
  }
  {
    NoiseModel n = ok;
    n.initial_velocity_std[2] = -0.1;
    ExpectErrorNaming([&] { n.Validate(7); }, {"initial_velocity_std[2]", "-0.1"});
  }
  {
    NoiseModel n = ok;
    n.acceleration_psd[6] = NAN;
    ExpectErrorNaming([&] { n.Validate(7); }, {"acceleration_psd[6]", "nan"});
  }
  {
    NoiseModel n = ok;
    n.acceleration_psd = Eigen::VectorXd();
    ExpectErrorNaming([&] { n.Validate(7); }, {"acceleration_psd", "0 values"});
  }
  {
    NoiseModel n = ok;
    n.camera_position_std = 0;
    ExpectErrorNaming([&] { n.Validate(7); }, {"camera_position_std", "= 0"});
  }
  {
    NoiseModel n = ok;
    n.camera_orientation_std = -0.5;
    ExpectErrorNaming([&] { n.Validate(7); }, {"camera_orientation_std", "-0.5"});
  }
  {
    // an executor may simulate a noise-free camera, never a negative std; errors name the caller
    NoiseModel n = ok;
    n.camera_position_std = 0;
    EXPECT_NO_THROW(n.Validate(7, "Execute", true));
    n.camera_position_std = -1e-3;
    ExpectErrorNaming([&] { n.Validate(7, "Execute", true); }, {"Execute:", "camera_position_std"});
  }
  {
    NoiseModel n = ok;
    n.encoder_std = -1e-3;
    ExpectErrorNaming([&] { n.Validate(7); }, {"encoder_std", "-0.001"});
  }
  EXPECT_NO_THROW(ok.Validate(7));
  ExpectErrorNaming([&] { ok.Validate(6); }, {"initial_position_std", "expected 6"});
}

TEST(LqgValidate, ComputeRejectsBadInput) {
  const Robot& robot = ProbeArm();
  const Trajectory traj = ProbeTrajectory(5, 0.2);
  const NoiseModel noise = NoiseModel::Default(7);
  {
    NoiseModel bad = noise;
    bad.camera_position_std = 0;
    ExpectErrorNaming([&] { ComputeLqgMp(robot, traj, bad); }, {"camera_position_std"});
  }
  {
    LqgSettings s;
    s.velocity_weight = -1;
    ExpectErrorNaming([&] { ComputeLqgMp(robot, traj, noise, s); }, {"velocity_weight", "-1"});
  }
  {
    LqgSettings s;
    s.control_weight = 0;
    ExpectErrorNaming([&] { ComputeLqgMp(robot, traj, noise, s); }, {"control_weight", "0"});
  }
  {
    LqgSettings s;
    s.control_period = -0.05;
    ExpectErrorNaming([&] { ComputeLqgMp(robot, traj, noise, s); }, {"control_period", "-0.05"});
  }
  {
    Trajectory t = traj;
    t.q.resize(1);
    t.qd.resize(1);
    t.qdd.resize(1);
    ExpectErrorNaming([&] { ComputeLqgMp(robot, t, noise); }, {"1 waypoints"});
  }
  {
    Trajectory t = traj;
    t.dt = 0;
    ExpectErrorNaming([&] { ComputeLqgMp(robot, t, noise); }, {"dt", "0"});
  }
  {
    Trajectory t = traj;
    t.q[3] = Eigen::VectorXd::Zero(6);
    ExpectErrorNaming([&] { ComputeLqgMp(robot, t, noise); }, {"waypoint 3"});
  }
  {
    Trajectory t = traj;
    t.qd.pop_back();
    ExpectErrorNaming([&] { ComputeLqgMp(robot, t, noise); }, {"velocities"});
  }
  const LqgResult lqg = ComputeLqgMp(robot, traj, noise);
  ExpectErrorNaming([&] { lqg.StateCovariance(5); }, {"StateCovariance", "5"});
  ExpectErrorNaming([&] { lqg.PositionCovariance(-1); }, {"PositionCovariance", "-1"});
}

// --- control steps between waypoints -------------------------------------------------------

TEST(LqgControlSteps, SplitEachIntervalIntoTheFewestStepsNoLongerThanThePeriod) {
  EXPECT_EQ(ControlSubsteps(0.12, 0), 1);
  EXPECT_EQ(ControlSubsteps(0.12, 0.05), 3);
  EXPECT_EQ(ControlSubsteps(0.1, 0.05), 2);  // exactly twice: not 3 by rounding
  EXPECT_EQ(ControlSubsteps(0.3, 0.1), 3);
  EXPECT_EQ(ControlSubsteps(0.12, 0.12), 1);
  EXPECT_EQ(ControlSubsteps(0.12, 0.5), 1);
}

// LQG-MP with S control steps per waypoint interval is LQG-MP with one step per interval along
// the same motion sampled S times as densely (the reference spline at the control steps).
TEST(LqgControlSteps, EqualPerWaypointLqgMpOnTheDenserSampledTrajectory) {
  const Robot& robot = ProbeArm();
  const Trajectory traj = ProbeTrajectory(6, 0.2);
  const NoiseModel noise = NoiseModel::Default(7);
  LqgSettings settings;
  settings.control_period = 0.07;  // 0.2 s in 3 steps
  const LqgResult fine = ComputeLqgMp(robot, traj, noise, settings);
  ASSERT_EQ(fine.substeps, 3);
  EXPECT_EQ(fine.size(), 6);
  EXPECT_EQ(fine.control_steps(), 16);
  EXPECT_EQ(fine.dt, 0.2);

  Trajectory dense;
  dense.dt = 0.2 / 3;
  for (int j = 0; j < 16; ++j) {
    const TrajectoryPoint p = Sample(traj, j * dense.dt);
    dense.q.push_back(j % 3 == 0 ? traj.q[j / 3] : p.q);
    dense.qd.push_back(p.qd);
    dense.qdd.push_back(p.qdd);
  }
  const LqgResult ref = ComputeLqgMp(robot, dense, noise);
  ASSERT_EQ(ref.control_steps(), 16);
  EXPECT_LT(RelativeError(fine.A, ref.A), 1e-14);
  EXPECT_LT(RelativeError(fine.B, ref.B), 1e-14);
  EXPECT_LT(RelativeError(fine.M, ref.M), 1e-14);
  ASSERT_EQ(fine.L.size(), 15u);
  for (int j = 0; j < 16; ++j) {
    EXPECT_LT(RelativeError(fine.H[j], ref.H[j]), 1e-12) << "step " << j;
    EXPECT_LT(RelativeError(fine.K[j], ref.K[j]), 1e-10) << "step " << j;
    EXPECT_LT(RelativeError(fine.P[j], ref.P[j]), 1e-10) << "step " << j;
    EXPECT_LT(RelativeError(fine.R[j], ref.R[j]), 1e-10) << "step " << j;
    if (j < 15) {
      EXPECT_LT(RelativeError(fine.L[j], ref.L[j]), 1e-10) << "step " << j;
    }
  }
  // the waypoints are every third step
  for (int t = 0; t < 6; ++t) {
    EXPECT_EQ(fine.StateCovariance(t), ref.StateCovariance(3 * t)) << "waypoint " << t;
    EXPECT_EQ(fine.PositionCovariance(t), ref.PositionCovariance(3 * t)) << "waypoint " << t;
  }
  EXPECT_EQ(fine.PositionCovariances().size(), 6u);
  // observing three times as often tightens the distribution
  const LqgResult coarse = ComputeLqgMp(robot, traj, noise);
  EXPECT_LT(fine.PositionCovariance(5).trace(), 0.8 * coarse.PositionCovariance(5).trace());
  ExpectErrorNaming([&] { fine.StateCovariance(6); }, {"StateCovariance", "6"});
}

// --- the Baxter scene ----------------------------------------------------------------------

TEST(LqgScene, PoleSceneTrajectoryGivesFiniteCovariancesOfDocumentedSize) {
  const Robot robot = Robot::Load(SourcePath("scenes/tabletop_pole.xml"));
  const Eigen::VectorXd home = robot.HomeArm();
  Eigen::VectorXd goal = home;
  goal[0] += 0.3;
  goal[3] -= 0.2;
  const int T = 20;
  const Trajectory traj = TimeParameterize(Resample({home, goal}, T), 0.2);
  const NoiseModel noise = NoiseModel::Default(robot.dof());
  const LqgResult lqg = ComputeLqgMp(robot, traj, noise);
  ASSERT_EQ(lqg.size(), T);
  ASSERT_EQ(static_cast<int>(lqg.H.size()), T);
  ASSERT_EQ(static_cast<int>(lqg.L.size()), T - 1);
  ASSERT_EQ(static_cast<int>(lqg.K.size()), T);
  ASSERT_EQ(static_cast<int>(lqg.P.size()), T);
  DataPtr d = robot.MakeData();
  for (int t = 0; t < T; ++t) {
    EXPECT_EQ(lqg.H[t].rows(), 13);  // camera pose and encoders
    EXPECT_EQ(lqg.H[t].cols(), 14);
    EXPECT_EQ(lqg.H[t].topLeftCorner(6, 7), robot.EndEffectorJacobian(d.get(), traj.q[t]));
    EXPECT_EQ(lqg.K[t].rows(), 14);
    EXPECT_EQ(lqg.K[t].cols(), 13);
    EXPECT_EQ(lqg.R[t].rows(), 28);
    EXPECT_EQ(lqg.R[t].cols(), 28);
    EXPECT_TRUE(lqg.R[t].allFinite()) << "t " << t;
    EXPECT_TRUE(lqg.K[t].allFinite()) << "t " << t;
    if (t + 1 < T) {
      EXPECT_TRUE(lqg.L[t].allFinite()) << "t " << t;
    }
    // the documented scale of the defaults: joint std of 0.005-0.03 rad along the trajectory
    const Eigen::VectorXd std = lqg.PositionCovariance(t).diagonal().cwiseSqrt();
    EXPECT_GE(std.minCoeff(), 0.001) << "t " << t;
    EXPECT_LE(std.maxCoeff(), 0.03) << "t " << t;
  }
}

TEST(NoiseModel, ScaledMultipliesStdsAndTheDensityBySquare) {
  const NoiseModel base = NoiseModel::Default(7);
  const NoiseModel twice = base.Scaled(2);
  EXPECT_TRUE(twice.initial_position_std.isApprox(2 * base.initial_position_std));
  EXPECT_TRUE(twice.initial_velocity_std.isApprox(2 * base.initial_velocity_std));
  EXPECT_TRUE(twice.acceleration_psd.isApprox(4 * base.acceleration_psd));
  EXPECT_DOUBLE_EQ(twice.camera_position_std, 2 * base.camera_position_std);
  EXPECT_DOUBLE_EQ(twice.camera_orientation_std, 2 * base.camera_orientation_std);
  EXPECT_DOUBLE_EQ(twice.encoder_std, 2 * base.encoder_std);
  for (double bad : {0.0, -1.0, std::numeric_limits<double>::infinity(),
                     std::numeric_limits<double>::quiet_NaN()}) {
    try {
      base.Scaled(bad);
      FAIL() << "expected pchekov::Error for " << bad;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("positive and finite"), std::string::npos) << e.what();
    }
  }
}

// --- the joint distribution of the whole motion ---------------------------------------------

// a noise model whose transient matters, with distinct values per joint
NoiseModel TransientNoise() {
  NoiseModel noise = NoiseModel::Default(7);
  noise.initial_position_std << 0.02, 0.01, 0.03, 0.015, 0.01, 0.02, 0.025;
  noise.initial_velocity_std << 0.01, 0.02, 0.01, 0.03, 0.02, 0.01, 0.02;
  return noise;
}

// control-step pairs (k, j), k >= j, that the joint checks look at: neighbours, far apart, the
// whole motion
std::vector<std::pair<int, int>> StepPairs(int J) {
  return {{1, 0}, {J / 2, J / 2 - 1}, {J / 2, 0}, {J - 1, J / 2}, {J - 1, 0}, {J - 1, J - 2}};
}

// the empirical cross-covariances E[y_k y_j^T] of `draws` (each 28 x J, zero mean) against
// CrossCovariance, entry by entry within 5.5 standard errors sqrt((C_kk(a,a) C_jj(b,b) +
// C(a,b)^2) / n) of a Gaussian product's mean; about 4700 entries, so a false alarm has
// probability ~1e-4
void ExpectCrossCovariancesMatch(const LqgResult& lqg, const std::vector<Eigen::MatrixXd>& draws,
                                 const std::string& what) {
  const int J = lqg.control_steps();
  const double n = static_cast<double>(draws.size());
  std::vector<std::pair<int, int>> pairs = StepPairs(J);
  pairs.push_back({J / 2, J / 2});
  for (const auto& [k, j] : pairs) {
    Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(28, 28);
    for (const Eigen::MatrixXd& y : draws) sum.noalias() += y.col(k) * y.col(j).transpose();
    const Eigen::MatrixXd empirical = sum / n;
    const Eigen::MatrixXd C = lqg.CrossCovariance(k, j);
    for (int a = 0; a < 28; ++a) {
      for (int b = 0; b < 28; ++b) {
        const double se = std::sqrt((lqg.R[k](a, a) * lqg.R[j](b, b) + C(a, b) * C(a, b)) / n);
        ASSERT_LE(std::abs(empirical(a, b) - C(a, b)), 5.5 * se + 1e-15)
            << what << ": steps " << k << "," << j << " entry " << a << "," << b << ": empirical "
            << empirical(a, b) << " predicted " << C(a, b);
      }
    }
  }
}


// draws through the library's sampler from independent standard normal inputs
std::vector<Eigen::MatrixXd> SamplerDraws(const LqgResult& lqg, int count, std::uint64_t seed) {
  GaussianSampler gauss(seed);
  std::vector<Eigen::MatrixXd> out;
  for (int s = 0; s < count; ++s)
    out.push_back(lqg.SampleDeviations(gauss.Standard(lqg.InputSize())));
  return out;
}

TEST(LqgJointDistribution, CrossCovarianceMatchesMonteCarloOfClosedLoop) {
  const Robot& robot = ProbeArm();
  for (double period : {0.0, 0.07}) {
    LqgSettings settings;
    settings.control_period = period;
    const LqgResult lqg = ComputeLqgMp(robot, ProbeTrajectory(8, 0.2), TransientNoise(), settings);
    EXPECT_EQ(lqg.substeps, period > 0 ? 3 : 1);
    ExpectCrossCovariancesMatch(lqg, SimulateClosedLoop(lqg, 20000, 777),
                                fmt::format("closed loop, control_period {}", period));
  }
}

TEST(LqgJointDistribution, SamplerMatchesMarginalAndCrossCovariances) {
  const Robot& robot = ProbeArm();
  for (double period : {0.0, 0.07}) {
    LqgSettings settings;
    settings.control_period = period;
    const LqgResult lqg = ComputeLqgMp(robot, ProbeTrajectory(8, 0.2), TransientNoise(), settings);
    const int J = lqg.control_steps();
    EXPECT_EQ(lqg.InputSize(), 14 + (J - 1) * (14 + 13));
    const std::vector<Eigen::MatrixXd> draws = SamplerDraws(lqg, 20000, 4242);
    ExpectCrossCovariancesMatch(lqg, draws, fmt::format("sampler, control_period {}", period));
    // every marginal R_j as a whole: relative frobenius error of a 20000-sample covariance
    for (int j = 0; j < J; ++j) {
      Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(28, 28);
      for (const Eigen::MatrixXd& y : draws) sum.noalias() += y.col(j) * y.col(j).transpose();
      EXPECT_LT(RelativeError(sum / 20000.0, lqg.R[j]), 0.05) << "step " << j;
    }
  }
}

// the cross-covariance is the recursion's: symmetric in its arguments, R on the diagonal, the
// waypoint form a block of the step form
TEST(LqgJointDistribution, CrossCovarianceStructure) {
  LqgSettings settings;
  settings.control_period = 0.1;
  const LqgResult lqg =
      ComputeLqgMp(ProbeArm(), ProbeTrajectory(6, 0.2), TransientNoise(), settings);
  ASSERT_EQ(lqg.substeps, 2);
  const int J = lqg.control_steps();
  ASSERT_EQ(static_cast<int>(lqg.F.size()), J);
  EXPECT_EQ(lqg.CrossCovariance(3, 3), lqg.R[3]);
  EXPECT_EQ(lqg.CrossCovariance(2, 7), lqg.CrossCovariance(7, 2).transpose());
  EXPECT_LT(RelativeError(lqg.CrossCovariance(4, 3), lqg.F[4] * lqg.R[3]), 1e-14);
  EXPECT_EQ(lqg.StateCrossCovariance(3, 1), lqg.CrossCovariance(6, 2).topLeftCorner(14, 14));
  EXPECT_EQ(lqg.StateCrossCovariance(2, 2), lqg.StateCovariance(2));
  EXPECT_THROW(lqg.CrossCovariance(J, 0), Error);
  EXPECT_THROW(lqg.CrossCovariance(0, -1), Error);
  EXPECT_THROW(lqg.StateCrossCovariance(6, 0), Error);
  EXPECT_THROW(lqg.SampleDeviations(Eigen::VectorXd::Zero(lqg.InputSize() - 1)), Error);
  EXPECT_THROW(lqg.DeviationAt(Eigen::MatrixXd::Zero(28, J - 1), 0.1), Error);
}

// between control steps: the double integrator under the step's feedback, plus the hermite
// bridge of its process noise; exactly the quadratic without process noise, and continuous
TEST(LqgJointDistribution, DeviationBetweenStepsFollowsTheClosedLoop) {
  LqgSettings settings;
  settings.control_period = 0.1;
  NoiseModel quiet = TransientNoise();
  quiet.acceleration_psd.setZero();
  for (const NoiseModel& noise : {TransientNoise(), quiet}) {
    const LqgResult lqg = ComputeLqgMp(ProbeArm(), ProbeTrajectory(6, 0.2), noise, settings);
    const double dc = lqg.dt / lqg.substeps;
    GaussianSampler gauss(99);
    const Eigen::MatrixXd y = lqg.SampleDeviations(gauss.Standard(lqg.InputSize()));
    for (int j = 0; j + 1 < lqg.control_steps(); ++j) {
      const Eigen::VectorXd xb = y.col(j).head(14), next = y.col(j + 1).head(14);
      EXPECT_LT((lqg.DeviationAt(y, j * dc) - xb).norm(), 1e-14) << "step " << j;
      EXPECT_LT((lqg.DeviationAt(y, (j + 1) * dc - 1e-13) - next).norm(), 1e-9) << "step " << j;
      const Eigen::VectorXd u = lqg.L[j] * y.col(j).tail(14);
      const Eigen::VectorXd m = next - lqg.A * xb - lqg.B * u;
      if (noise.acceleration_psd.maxCoeff() == 0) {
        EXPECT_LT(m.norm(), 1e-14);
      }
      for (double r : {0.25, 0.5, 0.8}) {
        const double s = r * dc;
        Eigen::VectorXd expected(14);
        expected.head(7) = xb.head(7) + s * xb.tail(7) + 0.5 * s * s * u +
                           (3 * r * r - 2 * r * r * r) * m.head(7) +
                           dc * (r * r * r - r * r) * m.tail(7);
        expected.tail(7) =
            xb.tail(7) + s * u + 6 * r * (1 - r) / dc * m.head(7) + (3 * r * r - 2 * r) * m.tail(7);
        EXPECT_LT((lqg.DeviationAt(y, j * dc + s) - expected).norm(), 1e-12)
            << "step " << j << " r " << r;
      }
    }
  }
}

}  // namespace
}  // namespace pchekov
