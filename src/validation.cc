#include "pchekov/validation.h"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <boost/math/distributions/chi_squared.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "joint_drive.h"
#include "pchekov/collision.h"
#include "pchekov/error.h"
#include "pchekov/executor.h"

namespace pchekov {
namespace {

using Json = nlohmann::ordered_json;

double RelativeError(const Eigen::MatrixXd& actual, const Eigen::MatrixXd& expected,
                     double scale) {
  return scale > 0 ? (actual - expected).norm() / scale : (actual - expected).norm();
}

Eigen::Vector3d RotationVector(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

void CheckSettings(const ValidationSettings& s) {
  if (s.runs < 30) {
    throw Error(fmt::format("ValidateModels: field runs = {} must be >= 30", s.runs));
  }
  const std::pair<const char*, double> positive[] = {
      {"fd_step", s.fd_step},
      {"probe_sigmas", s.probe_sigmas},
      {"dynamics_tolerance", s.dynamics_tolerance},
      {"jacobian_tolerance", s.jacobian_tolerance},
      {"nonlinearity_tolerance", s.nonlinearity_tolerance},
      {"covariance_tolerance", s.covariance_tolerance},
      {"nees_tolerance", s.nees_tolerance},
      {"risk_tolerance", s.risk_tolerance}};
  for (const auto& [name, value] : positive) {
    if (!(value > 0) || !std::isfinite(value)) {
      throw Error(
          fmt::format("ValidateModels: field {} = {:g} must be finite and > 0", name, value));
    }
  }
}

// the executor's computed-torque law (include/pchekov/executor.h) on the physics model: ctrl
// for arm acceleration a_arm, the other hinge and slide joints held at home by a pd law
class ComputedTorque {
 public:
  ComputedTorque(const Robot& robot, const mjModel* m, const ExecutionSettings& es)
      : robot_(robot), m_(m), es_(es), drive_(internal::MakeJointDrive(robot, m)) {}

  // ctrl (nu) at d's state; runs mj_forward on d
  Eigen::VectorXd Ctrl(mjData* d, const Eigen::VectorXd& a_arm) const {
    mj_forward(m_, d);
    const int nv = m_->nv;
    Eigen::VectorXd a = Eigen::VectorXd::Zero(nv), Ma(nv);
    for (int i = 0; i < robot_.dof(); ++i) a[robot_.dof_address()[i]] = a_arm[i];
    for (const internal::JointDrive::Hold& j : drive_.hold) {
      a[j.dof] =
          es_.hold_stiffness * (j.home - d->qpos[j.qpos]) - es_.hold_damping * d->qvel[j.dof];
    }
    mj_mulM(m_, d, Ma.data(), a.data());
    Eigen::VectorXd ctrl = Eigen::VectorXd::Zero(m_->nu);
    for (int i = 0; i < m_->nu; ++i) {
      const int v = drive_.motor_dof[i];
      if (v < 0) continue;
      const double hd = drive_.implicit_damping[v];
      double c = (Ma[v] + hd * a[v] + d->qfrc_bias[v] - d->qfrc_passive[v]) / drive_.motor_gear[i];
      if (m_->actuator_ctrllimited[i]) {
        c = std::clamp(c, m_->actuator_ctrlrange[2 * i], m_->actuator_ctrlrange[2 * i + 1]);
      }
      ctrl[i] = c;
    }
    return ctrl;
  }

 private:
  const Robot& robot_;
  const mjModel* m_;
  ExecutionSettings es_;
  internal::JointDrive drive_;
};

// one physics step under computed torque, linearized at waypoint t's nominal state
StepLinearization LinearizeStep(const Robot& robot, const mjModel* m, mjData* d,
                                const ComputedTorque& law, const Trajectory& traj, int t,
                                const LqgResult& lqg, int n, double eps) {
  const int dof = robot.dof(), nv = m->nv, nu = m->nu, nx = 2 * nv + m->na;
  const std::vector<int>& qadr = robot.qpos_address();
  const std::vector<int>& vadr = robot.dof_address();
  const double h = m->opt.timestep;
  auto set_state = [&](const Eigen::VectorXd& q, const Eigen::VectorXd& qd) {
    mju_copy(d->qpos, robot.home_qpos().data(), m->nq);
    mju_zero(d->qvel, nv);
    mju_zero(d->act, m->na);
    mju_zero(d->qfrc_applied, nv);
    for (int i = 0; i < dof; ++i) {
      d->qpos[qadr[i]] = q[i];
      d->qvel[vadr[i]] = qd[i];
    }
    d->time = t * traj.dt;
  };

  // derivatives of the control law in the arm state and the feedback acceleration
  Eigen::MatrixXd Cx(nu, 2 * dof), Cu(nu, dof);
  for (int c = 0; c < 2 * dof; ++c) {
    Eigen::VectorXd q = traj.q[t], qd = traj.qd[t];
    Eigen::VectorXd& x = c < dof ? q : qd;
    const int i = c % dof;
    x[i] += eps;
    set_state(q, qd);
    const Eigen::VectorXd plus = law.Ctrl(d, traj.qdd[t]);
    x[i] -= 2 * eps;
    set_state(q, qd);
    const Eigen::VectorXd minus = law.Ctrl(d, traj.qdd[t]);
    Cx.col(c) = (plus - minus) / (2 * eps);
  }
  set_state(traj.q[t], traj.qd[t]);
  for (int i = 0; i < dof; ++i) {
    Eigen::VectorXd a = traj.qdd[t];
    a[i] += eps;
    const Eigen::VectorXd plus = law.Ctrl(d, a);
    a[i] -= 2 * eps;
    const Eigen::VectorXd minus = law.Ctrl(d, a);
    Cu.col(i) = (plus - minus) / (2 * eps);
  }

  // the open-loop step at the nominal control, then the chain rule through the law
  set_state(traj.q[t], traj.qd[t]);
  const Eigen::VectorXd ctrl = law.Ctrl(d, traj.qdd[t]);
  for (int i = 0; i < nu; ++i) d->ctrl[i] = ctrl[i];
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  RowMajor A_fd(nx, nx), B_fd(nx, std::max(nu, 1));
  mjd_transitionFD(m, d, eps, 1, A_fd.data(), nu > 0 ? B_fd.data() : nullptr, nullptr, nullptr);
  std::vector<int> rows(2 * dof);  // arm positions (tangent) and velocities in mjd's state
  for (int i = 0; i < dof; ++i) {
    rows[i] = vadr[i];
    rows[dof + i] = nv + vadr[i];
  }
  Eigen::MatrixXd A_arm(2 * dof, 2 * dof), B_arm(2 * dof, nu);
  for (int r = 0; r < 2 * dof; ++r) {
    for (int c = 0; c < 2 * dof; ++c) A_arm(r, c) = A_fd(rows[r], rows[c]);
    for (int a = 0; a < nu; ++a) B_arm(r, a) = B_fd(rows[r], a);
  }
  const Eigen::MatrixXd Phi = A_arm + B_arm * Cx;
  const Eigen::MatrixXd Gamma = B_arm * Cu;

  const Eigen::MatrixXd I_dof = Eigen::MatrixXd::Identity(dof, dof);
  const Eigen::MatrixXd I_n = Eigen::MatrixXd::Identity(2 * dof, 2 * dof);
  Eigen::MatrixXd A_h = I_n, B_h(2 * dof, dof);
  A_h.topRightCorner(dof, dof) = h * I_dof;
  B_h << h * h * I_dof, h * I_dof;
  StepLinearization out;
  out.waypoint = t;
  out.step_a_error = RelativeError(Phi, A_h, (A_h - I_n).norm());
  out.step_b_error = RelativeError(Gamma, B_h, B_h.norm());
  // the step map held over the interval
  Eigen::MatrixXd power = I_n, Bsum = Eigen::MatrixXd::Zero(2 * dof, dof);
  for (int k = 0; k < n; ++k) {
    Bsum += power * Gamma;
    power = Phi * power;
  }
  out.interval_a_error = RelativeError(power, lqg.A, (lqg.A - I_n).norm());
  out.interval_b_error = RelativeError(Bsum, lqg.B, lqg.B.norm());
  return out;
}

IdentifiedDynamics IdentifyDynamics(const ExecutionResult& runs, const LqgResult& lqg) {
  const int n = static_cast<int>(lqg.A.rows()), dof = static_cast<int>(lqg.B.cols());
  const int T = lqg.size();
  Eigen::MatrixXd XX = Eigen::MatrixXd::Zero(n + dof, n + dof), YX = Eigen::MatrixXd::Zero(n, n + dof);
  Eigen::MatrixXd YY = Eigen::MatrixXd::Zero(n, n);
  IdentifiedDynamics out;
  for (const ExecutionRun& run : runs.runs) {
    const int reached = static_cast<int>(std::min(run.waypoint_deviation.size(),
                                                  run.waypoint_estimate.size()));
    for (int t = 0; t + 1 < std::min(reached, T); ++t) {
      Eigen::VectorXd x(n + dof);
      x << run.waypoint_deviation[t], lqg.L[t] * run.waypoint_estimate[t];
      const Eigen::VectorXd& y = run.waypoint_deviation[t + 1];
      XX += x * x.transpose();
      YX += y * x.transpose();
      YY += y * y.transpose();
      ++out.samples;
    }
  }
  if (out.samples <= n + dof) return out;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(XX);
  const Eigen::MatrixXd theta = ldlt.solve(YX.transpose()).transpose();  // (n x n + dof)
  // residual covariance: (YY - theta XY) / (samples - regressors)
  const Eigen::MatrixXd M_id = (YY - theta * YX.transpose()) / (out.samples - n - dof);
  out.A = theta.leftCols(n);
  out.B = theta.rightCols(dof);
  out.M = 0.5 * (M_id + M_id.transpose());
  const Eigen::MatrixXd I_n = Eigen::MatrixXd::Identity(n, n);
  const double a_scale = (lqg.A - I_n).norm(), b_scale = lqg.B.norm(), m_scale = lqg.M.norm();
  out.a_error = RelativeError(out.A, lqg.A, a_scale);
  out.b_error = RelativeError(out.B, lqg.B, b_scale);
  out.m_error = RelativeError(out.M, lqg.M, m_scale);
  // sampling: cov(vec theta) = (XX)^-1 kron M, so E|dA|^2 = tr(M) tr((XX)^-1 on A's columns)
  const Eigen::MatrixXd XXinv = ldlt.solve(Eigen::MatrixXd::Identity(n + dof, n + dof));
  const double trM = out.M.trace();
  out.a_sampling = std::sqrt(std::max(0.0, trM * XXinv.diagonal().head(n).sum())) / a_scale;
  out.b_sampling = std::sqrt(std::max(0.0, trM * XXinv.diagonal().tail(dof).sum())) / b_scale;
  out.m_sampling = m_scale > 0 ? std::sqrt((trM * trM + out.M.squaredNorm()) / out.samples) /
                                     m_scale
                               : 0;
  return out;
}

ObservationValidation ValidateObservation(const Robot& robot, const Trajectory& traj,
                                          const LqgResult& lqg, const ValidationSettings& s) {
  const int dof = robot.dof();
  DataPtr d = robot.MakeData();
  ObservationValidation out;
  for (int t = 0; t < traj.size(); ++t) {
    const Eigen::MatrixXd J = lqg.H[t].topLeftCorner(6, dof);
    Eigen::MatrixXd J_fd(6, dof);
    for (int i = 0; i < dof; ++i) {
      Eigen::VectorXd qp = traj.q[t], qm = traj.q[t];
      qp[i] += s.fd_step;
      qm[i] -= s.fd_step;
      const Eigen::Isometry3d Xp = robot.EndEffectorPose(d.get(), qp);
      const Eigen::Isometry3d Xm = robot.EndEffectorPose(d.get(), qm);
      J_fd.block(0, i, 3, 1) = (Xp.translation() - Xm.translation()) / (2 * s.fd_step);
      J_fd.block(3, i, 3, 1) =
          RotationVector(Xp.linear() * Xm.linear().transpose()) / (2 * s.fd_step);
    }
    ObservationWaypoint w;
    w.position_jacobian_error =
        RelativeError(J.topRows(3), J_fd.topRows(3), J_fd.topRows(3).norm());
    w.rotation_jacobian_error =
        RelativeError(J.bottomRows(3), J_fd.bottomRows(3), J_fd.bottomRows(3).norm());

    // first-order error of the pose at probe_sigmas along the covariance's principal axes,
    // relative to the predicted observation spread at that many sigmas
    const Eigen::MatrixXd S = lqg.PositionCovariance(t);
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(S);
    const double p_spread = s.probe_sigmas * std::sqrt((J.topRows(3) * S * J.topRows(3).transpose()).trace());
    const double r_spread =
        s.probe_sigmas * std::sqrt((J.bottomRows(3) * S * J.bottomRows(3).transpose()).trace());
    const Eigen::Isometry3d X0 = robot.EndEffectorPose(d.get(), traj.q[t]);
    for (int k = 0; k < dof; ++k) {
      const double lambda = eig.eigenvalues()[k];
      if (!(lambda > 0)) continue;
      for (double sign : {-1.0, 1.0}) {
        const Eigen::VectorXd delta = sign * s.probe_sigmas * std::sqrt(lambda) * eig.eigenvectors().col(k);
        const Eigen::Isometry3d X = robot.EndEffectorPose(d.get(), traj.q[t] + delta);
        const Eigen::Vector3d dp = X.translation() - X0.translation();
        const Eigen::Vector3d dr = RotationVector(X.linear() * X0.linear().transpose());
        if (p_spread > 0) {
          w.position_nonlinearity = std::max(
              w.position_nonlinearity, (dp - J.topRows(3) * delta).norm() / p_spread);
        }
        if (r_spread > 0) {
          w.rotation_nonlinearity = std::max(
              w.rotation_nonlinearity, (dr - J.bottomRows(3) * delta).norm() / r_spread);
        }
      }
    }
    out.max_jacobian_error =
        std::max({out.max_jacobian_error, w.position_jacobian_error, w.rotation_jacobian_error});
    out.max_nonlinearity =
        std::max({out.max_nonlinearity, w.position_nonlinearity, w.rotation_nonlinearity});
    out.waypoints.push_back(w);
  }
  out.ok = out.max_jacobian_error <= s.jacobian_tolerance &&
           out.max_nonlinearity <= s.nonlinearity_tolerance;
  return out;
}

// runs' deviations less the noise-free offsets
DistributionValidation ValidateDistribution(const ExecutionResult& runs, const LqgResult& lqg,
                                            const std::vector<Eigen::VectorXd>& offsets,
                                            const ValidationSettings& s) {
  const int n = static_cast<int>(lqg.A.rows()), dof = static_cast<int>(lqg.B.cols());
  DistributionValidation out;
  out.ok = true;
  for (int t = 0; t < lqg.size(); ++t) {
    DistributionWaypoint w;
    const Eigen::MatrixXd Sigma = lqg.StateCovariance(t);
    Eigen::MatrixXd C = Eigen::MatrixXd::Zero(n, n);
    Eigen::VectorXd mean = Eigen::VectorXd::Zero(n);
    std::vector<const Eigen::VectorXd*> samples;
    for (const ExecutionRun& run : runs.runs) {
      if (static_cast<int>(run.waypoint_deviation.size()) > t) {
        samples.push_back(&run.waypoint_deviation[t]);
      }
    }
    w.runs = static_cast<int>(samples.size());
    if (w.runs == 0) {
      out.ok = false;
      out.waypoints.push_back(w);
      continue;
    }
    for (const Eigen::VectorXd* e : samples) {
      C += *e * e->transpose();
      mean += *e;
    }
    C /= w.runs;
    mean /= w.runs;
    w.position_std_predicted = std::sqrt(Sigma.diagonal().head(dof).mean());
    w.position_std_empirical = std::sqrt(C.diagonal().head(dof).mean());
    const double scale = Sigma.norm();
    w.covariance_error = RelativeError(C, Sigma, scale);
    w.covariance_sampling =
        scale > 0 ? std::sqrt((Sigma.trace() * Sigma.trace() + Sigma.squaredNorm()) / w.runs) / scale
                  : 0;
    w.covariance_bound = 2 * w.covariance_sampling + s.covariance_tolerance;
    const double k = static_cast<double>(n) * w.runs;
    w.nees_lower = ChiSquareQuantile(0.025, k) / w.runs;
    w.nees_upper = ChiSquareQuantile(0.975, k) / w.runs;
    w.mean_bound = ChiSquareQuantile(0.99, n);
    const Eigen::LLT<Eigen::MatrixXd> llt(Sigma);
    bool nees_ok = false;
    if (t < static_cast<int>(offsets.size())) {
      w.offset_position = offsets[t].head(dof).cwiseAbs().maxCoeff();
      w.offset_velocity = offsets[t].tail(dof).cwiseAbs().maxCoeff();
    }
    if (llt.info() == Eigen::Success && Sigma.diagonal().minCoeff() > 0) {
      if (t < static_cast<int>(offsets.size())) {
        w.offset_mahalanobis = offsets[t].dot(llt.solve(offsets[t]));
      }
      double sum = 0;
      for (const Eigen::VectorXd* e : samples) sum += e->dot(llt.solve(*e));
      w.nees = sum / w.runs;
      w.mean_mahalanobis = w.runs * mean.dot(llt.solve(mean));
      if (w.nees < w.nees_lower || w.nees > w.nees_upper) ++out.waypoints_outside_nees_band;
      nees_ok = w.nees >= w.nees_lower - s.nees_tolerance * n &&
                w.nees <= w.nees_upper + s.nees_tolerance * n;
    } else {
      // a singular prediction (noise-free components): the frobenius test alone decides
      w.nees = w.mean_mahalanobis = std::nan("");
      nees_ok = true;
    }
    w.ok = w.covariance_error <= w.covariance_bound && nees_ok;
    out.ok = out.ok && w.ok;
    out.max_covariance_error = std::max(out.max_covariance_error, w.covariance_error);
    out.waypoints.push_back(w);
  }
  return out;
}

RiskValidation ValidateRisk(const CollisionChecker& checker, const Trajectory& traj,
                            const ExecutionResult& runs, const std::vector<double>& predicted,
                            const ValidationSettings& s) {
  const int T = traj.size(), dof = checker.robot().dof();
  RiskValidation out;
  out.available = static_cast<int>(predicted.size()) == T;
  std::vector<int> count(T, 0), reached(T, 0);
  int any = 0;
  DataPtr d = checker.robot().MakeData();
  for (const ExecutionRun& run : runs.runs) {
    std::vector<bool> flag(T, false);
    for (int t : run.colliding_waypoints) {
      if (t >= 0 && t < T) flag[t] = true;
    }
    any += run.collided_discrete;
    const int n_reached = std::min(T, static_cast<int>(run.waypoint_deviation.size()));
    for (int t = 0; t < n_reached; ++t) {
      ++reached[t];
      count[t] += flag[t];
      const Eigen::VectorXd q = traj.q[t] + run.waypoint_deviation[t].head(dof);
      out.checker_mismatches += checker.InCollision(d.get(), q) != flag[t];
    }
  }
  const int R = static_cast<int>(runs.runs.size());
  out.discrete = ClopperPearson(any, std::max(R, 1));
  out.ok = true;
  for (int t = 0; t < T; ++t) {
    RiskWaypoint w;
    w.predicted = out.available ? predicted[t] : std::nan("");
    w.empirical = ClopperPearson(count[t], std::max(reached[t], 1));
    out.empirical_sum += w.empirical.rate;
    if (out.available) {
      out.predicted_sum += w.predicted;
      w.ok = w.predicted >= w.empirical.lower - s.risk_tolerance &&
             w.predicted <= w.empirical.upper + s.risk_tolerance;
      out.ok = out.ok && w.ok;
    }
    out.waypoints.push_back(w);
  }
  out.ok = out.ok && out.available && out.checker_mismatches == 0;
  return out;
}

Json ToJson(const Eigen::MatrixXd& m) {
  Json rows = Json::array();
  for (int i = 0; i < m.rows(); ++i) {
    Json row = Json::array();
    for (int j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    rows.push_back(std::move(row));
  }
  return rows;
}

Json ToJson(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }

Json ToJson(const CollisionRate& r) {
  return {{"collisions", r.collisions}, {"runs", r.runs}, {"rate", r.rate},
          {"lower", r.lower},           {"upper", r.upper}};
}

// json has no nan: null instead
Json Number(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

}  // namespace

double ChiSquareQuantile(double p, double k) {
  if (!(k > 0) || !std::isfinite(k)) {
    throw Error(fmt::format("ChiSquareQuantile: degrees of freedom k = {:g} must be > 0", k));
  }
  if (!(p > 0 && p < 1)) throw Error(fmt::format("ChiSquareQuantile: p = {:g} not in (0, 1)", p));
  // Boost.Math reports through errno and the value it returns instead of throwing
  namespace policies = boost::math::policies;
  using NoThrow = policies::policy<policies::domain_error<policies::errno_on_error>,
                                   policies::pole_error<policies::errno_on_error>,
                                   policies::overflow_error<policies::errno_on_error>,
                                   policies::evaluation_error<policies::errno_on_error>,
                                   policies::rounding_error<policies::errno_on_error>>;
  const double x =
      boost::math::quantile(boost::math::chi_squared_distribution<double, NoThrow>(k), p);
  if (!std::isfinite(x)) {
    throw Error(fmt::format("ChiSquareQuantile: no finite quantile p = {:g} for k = {:g}", p, k));
  }
  return x;
}

namespace {

// the validation identifies the dynamics between waypoints: one control step per interval
void CheckOneControlStepPerInterval(const LqgResult& lqg, const LqgSettings& lqg_settings) {
  if (lqg.substeps > 1) {
    throw Error(fmt::format(
        "ValidateModels: the controller acts {} times per waypoint interval (control_period {:g} "
        "s); the validation identifies the dynamics between waypoints and needs one control step "
        "per interval (control_period 0)",
        lqg.substeps, lqg_settings.control_period));
  }
}

// what the report says it validated
ValidationReport ReportHeader(const Robot& robot, const Trajectory& trajectory,
                              const NoiseModel& noise, const LqgSettings& lqg_settings,
                              const ValidationSettings& settings) {
  ValidationReport report;
  report.scene = robot.scene_path();
  report.waypoints = trajectory.size();
  report.dt = trajectory.dt;
  report.runs = settings.runs;
  report.seed = settings.seed;
  report.noise = noise;
  report.lqg = lqg_settings;
  report.settings = settings;
  return report;
}

// executions of full length with contacts detected only, so that every waypoint is recorded
ExecutionSettings FullLengthExecutions(const ValidationSettings& settings) {
  ExecutionSettings es;
  es.runs = settings.runs;
  es.seed = settings.seed;
  es.stop_at_first_collision = false;
  es.contact_forces = false;
  return es;
}

// one physics step under computed torque, linearized at each interval's first waypoint
DynamicsValidation LinearizeDynamics(const Robot& robot, const Trajectory& trajectory,
                                     const LqgResult& lqg, const Executor& executor,
                                     const ExecutionSettings& es,
                                     const ValidationSettings& settings) {
  DynamicsValidation dyn;
  const mjModel* m = executor.physics_model();
  dyn.physics_timestep = executor.physics_timestep();
  dyn.steps_per_interval = executor.steps_per_waypoint();
  const ComputedTorque law(robot, m, es);
  DataPtr d = executor.MakeData();
  for (int t = 0; t + 1 < trajectory.size(); ++t) {
    const StepLinearization s = LinearizeStep(robot, m, d.get(), law, trajectory, t, lqg,
                                              dyn.steps_per_interval, settings.fd_step);
    dyn.max_step_error = std::max({dyn.max_step_error, s.step_a_error, s.step_b_error});
    dyn.max_interval_error =
        std::max({dyn.max_interval_error, s.interval_a_error, s.interval_b_error});
    dyn.steps.push_back(s);
  }
  spdlog::info("validate: dynamics linearized at {} waypoints (h {:.4f} s, {} steps per "
               "interval), max step error {:.2e}, interval {:.2e}",
               trajectory.size() - 1, dyn.physics_timestep, dyn.steps_per_interval,
               dyn.max_step_error, dyn.max_interval_error);
  return dyn;
}

// the waypoint deviations of the noise-free execution: what the executor tracks differs from
// the nominal
std::vector<Eigen::VectorXd> NoiseFreeOffsets(const Robot& robot, const Trajectory& trajectory,
                                              const NoiseModel& noise, const LqgResult& lqg,
                                              const ExecutionSettings& es) {
  NoiseModel zero = noise;
  zero.initial_position_std.setZero();
  zero.initial_velocity_std.setZero();
  zero.acceleration_psd.setZero();
  zero.camera_position_std = zero.camera_orientation_std = zero.encoder_std = 0;
  ExecutionSettings es0 = es;
  es0.runs = 1;
  const Executor noise_free(robot, trajectory, zero, lqg, es0);
  DataPtr d = noise_free.MakeData();
  return noise_free.RunOne(0, d.get()).waypoint_deviation;
}

// the runs with the noise-free offsets subtracted from their waypoint deviations
ExecutionResult SubtractOffsets(const ExecutionResult& runs,
                              const std::vector<Eigen::VectorXd>& offsets) {
  ExecutionResult corrected = runs;
  for (ExecutionRun& run : corrected.runs) {
    for (size_t t = 0; t < run.waypoint_deviation.size() && t < offsets.size(); ++t) {
      run.waypoint_deviation[t] -= offsets[t];
    }
  }
  return corrected;
}

// every dynamics error within tol; identified errors count beyond twice their sampling level
bool DynamicsAgree(const DynamicsValidation& dyn, double tol) {
  const IdentifiedDynamics& id = dyn.identified;
  return dyn.max_step_error <= tol && dyn.max_interval_error <= tol && id.samples > 0 &&
         id.a_error <= tol + 2 * id.a_sampling && id.b_error <= tol + 2 * id.b_sampling &&
         id.m_error <= tol + 2 * id.m_sampling;
}

void SayDynamicsDisagreements(const DynamicsValidation& dyn, double tol,
                              std::vector<std::string>& say) {
  if (dyn.max_step_error > tol) {
    say.push_back(fmt::format(
        "dynamics: one physics step of the full model under computed torque differs from the "
        "double integrator by {:.3g}% (bound {:.3g}%)",
        100 * dyn.max_step_error, 100 * tol));
  }
  if (dyn.max_interval_error > tol) {
    say.push_back(fmt::format(
        "dynamics: the full model's map over a waypoint interval differs from LQG-MP's A, B by "
        "{:.3g}% (bound {:.3g}%)",
        100 * dyn.max_interval_error, 100 * tol));
  }
  const IdentifiedDynamics& id = dyn.identified;
  if (id.samples == 0) {
    say.push_back("dynamics: too few executed intervals to identify the dynamics");
    return;
  }
  const std::pair<const char*, std::pair<double, double>> parts[] = {
      {"A", {id.a_error, id.a_sampling}},
      {"B", {id.b_error, id.b_sampling}},
      {"process noise M", {id.m_error, id.m_sampling}}};
  for (const auto& [name, e] : parts) {
    if (e.first > tol + 2 * e.second) {
      say.push_back(fmt::format(
          "dynamics: the {} identified from the executions differs from LQG-MP's by {:.3g}% "
          "(bound {:.3g}% + 2 x sampling {:.3g}%)",
          name, 100 * e.first, 100 * tol, 100 * e.second));
    }
  }
}

void SayObservationDisagreements(const ObservationValidation& obs,
                                 const ValidationSettings& settings,
                                 std::vector<std::string>& say) {
  if (obs.max_jacobian_error > settings.jacobian_tolerance) {
    say.push_back(fmt::format(
        "observation: H_t differs from finite differences of the end-effector pose by {:.3g} "
        "relative (bound {:.3g})",
        obs.max_jacobian_error, settings.jacobian_tolerance));
  }
  if (obs.max_nonlinearity > settings.nonlinearity_tolerance) {
    say.push_back(fmt::format(
        "observation: the pose is not linear over the predicted spread: first-order error "
        "{:.3g}% of the spread at {:.3g} sigma (bound {:.3g}%)",
        100 * obs.max_nonlinearity, settings.probe_sigmas, 100 * settings.nonlinearity_tolerance));
  }
}

// the covariance's disagreements, the noise-free execution's offset and the mean's bias
void SayDistributionDisagreements(const DistributionValidation& dist, int T,
                                  std::vector<std::string>& say) {
  std::vector<int> bad;
  for (int t = 0; t < T; ++t) {
    if (!dist.waypoints[t].ok) bad.push_back(t);
  }
  if (!bad.empty()) {
    say.push_back(fmt::format(
        "distribution: LQG-MP's state covariance disagrees with the executions at {} of {} "
        "waypoints ({}); max relative Frobenius error {:.3g}%",
        bad.size(), T, fmt::join(bad, ", "), 100 * dist.max_covariance_error));
  }
  int worst_offset = 0;
  for (int t = 0; t < T; ++t) {
    if (dist.waypoints[t].offset_mahalanobis > dist.waypoints[worst_offset].offset_mahalanobis) {
      worst_offset = t;
    }
  }
  if (dist.waypoints[worst_offset].offset_mahalanobis > 1) {
    const DistributionWaypoint& w = dist.waypoints[worst_offset];
    say.push_back(fmt::format(
        "executor: a noise-free execution deviates from the nominal by up to {:.3g} rad/s in "
        "velocity and {:.3g} rad in position at waypoint {} ({:.3g} predicted std): "
        "waypoint_deviation is measured against the spline's qd* while the executor tracks "
        "backward-difference velocities; the checks above subtract this offset",
        w.offset_velocity, w.offset_position, worst_offset, std::sqrt(w.offset_mahalanobis)));
  }
  int biased = 0;
  for (const DistributionWaypoint& w : dist.waypoints) biased += w.mean_mahalanobis > w.mean_bound;
  if (biased > 1 + T / 10) {
    say.push_back(fmt::format(
        "distribution: the executions' mean deviation is not zero at {} of {} waypoints "
        "(Mahalanobis norm above its 99% chi-square quantile)",
        biased, T));
  }
}

void SayRiskDisagreements(const RiskValidation& risk, const ValidationSettings& settings, int T,
                          std::vector<std::string>& say) {
  if (!risk.available) {
    say.push_back("risk: the plan has no predicted waypoint risks; calibration not checked");
  } else {
    int outside = 0;
    for (const RiskWaypoint& w : risk.waypoints) outside += !w.ok;
    if (outside > 0) {
      say.push_back(fmt::format(
          "risk: the predicted waypoint risk is outside the executions' 95% interval (+- {:.3g}) "
          "at {} of {} waypoints; predicted sum {:.3g}, empirical sum {:.3g}",
          settings.risk_tolerance, outside, T, risk.predicted_sum, risk.empirical_sum));
    }
  }
  if (risk.checker_mismatches > 0) {
    say.push_back(fmt::format(
        "risk: the executor's waypoint contact flags and CollisionChecker::InCollision at the "
        "same configurations disagree {} times",
        risk.checker_mismatches));
  }
}

// plain statements of what disagrees
std::vector<std::string> Disagreements(const ValidationReport& report,
                                       const ValidationSettings& settings) {
  std::vector<std::string> say;
  SayDynamicsDisagreements(report.dynamics, settings.dynamics_tolerance, say);
  SayObservationDisagreements(report.observation, settings, say);
  SayDistributionDisagreements(report.distribution, report.waypoints, say);
  SayRiskDisagreements(report.risk, settings, report.waypoints, say);
  return say;
}

}  // namespace

ValidationReport ValidateModels(const Robot& robot, const Trajectory& trajectory,
                                const NoiseModel& noise, const LqgSettings& lqg_settings,
                                const std::vector<double>& predicted_risk,
                                const ValidationSettings& settings,
                                const Context& context) {
  const auto start = std::chrono::steady_clock::now();
  CheckSettings(settings);
  const LqgResult lqg = ComputeLqgMp(robot, trajectory, noise, lqg_settings);
  CheckOneControlStepPerInterval(lqg, lqg_settings);
  ValidationReport report = ReportHeader(robot, trajectory, noise, lqg_settings, settings);

  // the models against the full dynamics and kinematics
  const ExecutionSettings es = FullLengthExecutions(settings);
  const Executor executor(robot, trajectory, noise, lqg, es);
  report.dynamics = LinearizeDynamics(robot, trajectory, lqg, executor, es, settings);
  report.observation = ValidateObservation(robot, trajectory, lqg, settings);

  // the models against noisy executions, less the noise-free execution's offsets
  const ExecutionResult runs = executor.RunBatch(nullptr, context);
  report.continuous_collision_rate =
      ClopperPearson(runs.continuous_collisions(), static_cast<int>(runs.runs.size()));
  spdlog::info("validate: {} executions in {:.1f} s, continuous collision rate {:.3f}",
               runs.runs.size(), runs.seconds, report.continuous_collision_rate.rate);
  const std::vector<Eigen::VectorXd> offsets = NoiseFreeOffsets(robot, trajectory, noise, lqg, es);
  const ExecutionResult corrected = SubtractOffsets(runs, offsets);
  report.dynamics.identified = IdentifyDynamics(corrected, lqg);
  report.dynamics.ok = DynamicsAgree(report.dynamics, settings.dynamics_tolerance);
  report.distribution = ValidateDistribution(corrected, lqg, offsets, settings);
  {
    const CollisionChecker checker(robot);
    report.risk = ValidateRisk(checker, trajectory, runs, predicted_risk, settings);
  }

  report.disagreements = Disagreements(report, settings);
  report.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  spdlog::info("validate: {} disagreements, {:.1f} s", report.disagreements.size(), report.seconds);
  return report;
}

std::string ValidationToJson(const ValidationReport& r) {
  Json out;
  out["scene"] = r.scene;
  out["plan"] = r.plan;
  out["waypoints"] = r.waypoints;
  out["dt"] = r.dt;
  out["runs"] = r.runs;
  out["seed"] = r.seed;
  out["noise"] = {{"initial_position_std", ToJson(r.noise.initial_position_std)},
                  {"initial_velocity_std", ToJson(r.noise.initial_velocity_std)},
                  {"acceleration_psd", ToJson(r.noise.acceleration_psd)},
                  {"camera_position_std", r.noise.camera_position_std},
                  {"camera_orientation_std", r.noise.camera_orientation_std},
                  {"encoder_std", r.noise.encoder_std}};
  out["lqg"] = {{"position_weight", r.lqg.position_weight},
                {"velocity_weight", r.lqg.velocity_weight},
                {"control_weight", r.lqg.control_weight},
                {"final_weight", r.lqg.final_weight}};
  const ValidationSettings& s = r.settings;
  out["bounds"] = {{"dynamics_tolerance", s.dynamics_tolerance},
                   {"jacobian_tolerance", s.jacobian_tolerance},
                   {"nonlinearity_tolerance", s.nonlinearity_tolerance},
                   {"probe_sigmas", s.probe_sigmas},
                   {"covariance_tolerance", s.covariance_tolerance},
                   {"nees_tolerance", s.nees_tolerance},
                   {"risk_tolerance", s.risk_tolerance},
                   {"fd_step", s.fd_step}};

  const DynamicsValidation& dyn = r.dynamics;
  Json steps = Json::array();
  for (const StepLinearization& st : dyn.steps) {
    steps.push_back({{"waypoint", st.waypoint},
                     {"step_a_error", st.step_a_error},
                     {"step_b_error", st.step_b_error},
                     {"interval_a_error", st.interval_a_error},
                     {"interval_b_error", st.interval_b_error}});
  }
  const IdentifiedDynamics& id = dyn.identified;
  out["dynamics"] = {{"ok", dyn.ok},
                     {"physics_timestep", dyn.physics_timestep},
                     {"steps_per_interval", dyn.steps_per_interval},
                     {"max_step_error", dyn.max_step_error},
                     {"max_interval_error", dyn.max_interval_error},
                     {"steps", std::move(steps)},
                     {"identified",
                      {{"samples", id.samples},
                       {"a_error", id.a_error},
                       {"b_error", id.b_error},
                       {"m_error", id.m_error},
                       {"a_sampling", id.a_sampling},
                       {"b_sampling", id.b_sampling},
                       {"m_sampling", id.m_sampling},
                       {"A", ToJson(id.A)},
                       {"B", ToJson(id.B)},
                       {"M", ToJson(id.M)}}}};

  Json obs = Json::array();
  for (const ObservationWaypoint& w : r.observation.waypoints) {
    obs.push_back({{"position_jacobian_error", w.position_jacobian_error},
                   {"rotation_jacobian_error", w.rotation_jacobian_error},
                   {"position_nonlinearity", w.position_nonlinearity},
                   {"rotation_nonlinearity", w.rotation_nonlinearity}});
  }
  out["observation"] = {{"ok", r.observation.ok},
                        {"max_jacobian_error", r.observation.max_jacobian_error},
                        {"max_nonlinearity", r.observation.max_nonlinearity},
                        {"waypoints", std::move(obs)}};

  Json dist = Json::array();
  for (const DistributionWaypoint& w : r.distribution.waypoints) {
    dist.push_back({{"runs", w.runs},
                    {"position_std_predicted", w.position_std_predicted},
                    {"position_std_empirical", w.position_std_empirical},
                    {"covariance_error", w.covariance_error},
                    {"covariance_sampling", w.covariance_sampling},
                    {"covariance_bound", w.covariance_bound},
                    {"nees", Number(w.nees)},
                    {"nees_lower", w.nees_lower},
                    {"nees_upper", w.nees_upper},
                    {"mean_mahalanobis", Number(w.mean_mahalanobis)},
                    {"mean_bound", w.mean_bound},
                    {"offset_position", w.offset_position},
                    {"offset_velocity", w.offset_velocity},
                    {"offset_mahalanobis", w.offset_mahalanobis},
                    {"ok", w.ok}});
  }
  out["distribution"] = {{"ok", r.distribution.ok},
                         {"max_covariance_error", r.distribution.max_covariance_error},
                         {"waypoints_outside_nees_band", r.distribution.waypoints_outside_nees_band},
                         {"waypoints", std::move(dist)}};

  Json risk = Json::array();
  for (const RiskWaypoint& w : r.risk.waypoints) {
    risk.push_back({{"predicted", Number(w.predicted)}, {"empirical", ToJson(w.empirical)},
                    {"ok", w.ok}});
  }
  out["risk"] = {{"ok", r.risk.ok},
                 {"available", r.risk.available},
                 {"predicted_sum", Number(r.risk.predicted_sum)},
                 {"empirical_sum", r.risk.empirical_sum},
                 {"discrete", ToJson(r.risk.discrete)},
                 {"checker_mismatches", r.risk.checker_mismatches},
                 {"waypoints", std::move(risk)}};
  out["continuous_collision_rate"] = ToJson(r.continuous_collision_rate);
  out["disagreements"] = r.disagreements;
  out["seconds"] = r.seconds;
  return out.dump(2) + "\n";
}

std::string ValidationToText(const ValidationReport& r) {
  std::ostringstream out;
  const ValidationSettings& s = r.settings;
  out << fmt::format("model validation: {} waypoints, dt {:.3g} s, {} runs, seed {}\n\n",
                     r.waypoints, r.dt, r.runs, r.seed);

  const DynamicsValidation& dyn = r.dynamics;
  out << fmt::format(
      "dynamics (full model under computed torque vs double integrator; bound {:.3g}%): {}\n",
      100 * s.dynamics_tolerance, dyn.ok ? "ok" : "DISAGREES");
  out << fmt::format("  physics step h {:.4g} s, {} steps per interval\n", dyn.physics_timestep,
                     dyn.steps_per_interval);
  out << "     t   step A   step B   interval A   interval B\n";
  for (const StepLinearization& st : dyn.steps) {
    out << fmt::format("  {:4} {:>8.2e} {:>8.2e} {:>12.2e} {:>12.2e}\n", st.waypoint,
                       st.step_a_error, st.step_b_error, st.interval_a_error, st.interval_b_error);
  }
  const IdentifiedDynamics& id = dyn.identified;
  out << fmt::format(
      "  identified from {} executed intervals: A {:.2e} (sampling {:.1e}), B {:.2e} "
      "({:.1e}), M {:.2e} ({:.1e})\n\n",
      id.samples, id.a_error, id.a_sampling, id.b_error, id.b_sampling, id.m_error, id.m_sampling);

  const ObservationValidation& obs = r.observation;
  out << fmt::format(
      "observation (H_t vs finite differences, bound {:.3g}; first-order error at {:.3g} sigma, "
      "bound {:.3g}%): {}\n",
      s.jacobian_tolerance, s.probe_sigmas, 100 * s.nonlinearity_tolerance,
      obs.ok ? "ok" : "DISAGREES");
  out << "     t   J pos    J rot    nonlin pos  nonlin rot\n";
  for (size_t t = 0; t < obs.waypoints.size(); ++t) {
    const ObservationWaypoint& w = obs.waypoints[t];
    out << fmt::format("  {:4} {:>8.1e} {:>8.1e} {:>11.2e} {:>11.2e}\n", t,
                       w.position_jacobian_error, w.rotation_jacobian_error,
                       w.position_nonlinearity, w.rotation_nonlinearity);
  }
  out << "\n";

  const DistributionValidation& dist = r.distribution;
  out << fmt::format(
      "distribution (LQG-MP state covariance vs executions; Frobenius bound 2 x sampling + "
      "{:.3g}%, NEES 95% chi-square band +- {:.3g}% of 2dof): {}\n",
      100 * s.covariance_tolerance, 100 * s.nees_tolerance, dist.ok ? "ok" : "DISAGREES");
  out << "     t  runs  std pred  std emp  cov err  bound    NEES  [band]            mean  "
         "offset(std)  ok\n";
  for (size_t t = 0; t < dist.waypoints.size(); ++t) {
    const DistributionWaypoint& w = dist.waypoints[t];
    out << fmt::format(
        "  {:4} {:5}  {:>8.5f} {:>8.5f}  {:>7.3f} {:>6.3f}  {:>6.2f} [{:>6.2f}, {:>6.2f}] "
        "{:>7.1f}  {:>11.2f}  {}\n",
        t, w.runs, w.position_std_predicted, w.position_std_empirical, w.covariance_error,
        w.covariance_bound, w.nees, w.nees_lower, w.nees_upper, w.mean_mahalanobis,
        std::sqrt(w.offset_mahalanobis), w.ok ? "yes" : "NO");
  }
  out << fmt::format("  {} of {} waypoints outside the 95% NEES band\n\n",
                     dist.waypoints_outside_nees_band, dist.waypoints.size());

  const RiskValidation& risk = r.risk;
  out << fmt::format(
      "risk (predicted waypoint risk vs fraction of runs in contact, Clopper-Pearson 95% +- "
      "{:.3g}): {}\n",
      s.risk_tolerance,
      !risk.available ? "not available"
      : risk.ok       ? "ok"
                      : "DISAGREES");
  out << "     t  predicted  empirical  [95% interval]\n";
  for (size_t t = 0; t < risk.waypoints.size(); ++t) {
    const RiskWaypoint& w = risk.waypoints[t];
    out << fmt::format("  {:4}  {:>9.4f}  {:>9.4f}  [{:.4f}, {:.4f}]{}\n", t, w.predicted,
                       w.empirical.rate, w.empirical.lower, w.empirical.upper,
                       risk.available && !w.ok ? "  <-" : "");
  }
  out << fmt::format(
      "  sum: predicted {:.4f}, empirical {:.4f}; runs in contact at a waypoint {:.4f} "
      "[{:.4f}, {:.4f}]; continuous {:.4f}; checker mismatches {}\n\n",
      risk.predicted_sum, risk.empirical_sum, risk.discrete.rate, risk.discrete.lower,
      risk.discrete.upper, r.continuous_collision_rate.rate, risk.checker_mismatches);

  if (r.disagreements.empty()) {
    out << "every model agrees within its bound\n";
  } else {
    out << "disagreements:\n";
    for (const std::string& d : r.disagreements) out << "  - " << d << "\n";
  }
  return out.str();
}

}  // namespace pchekov
