#include "pchekov/executor.h"

#include <spdlog/spdlog.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <functional>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>

#include "joint_drive.h"
#include "parallel.h"
#include "pchekov/collision.h"
#include "pchekov/error.h"

namespace pchekov {
namespace {

constexpr std::uint64_t kGolden = 0x9e3779b97f4a7c15ULL;

std::uint64_t SplitMix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

std::string Format(double v) {
  std::ostringstream out;
  out.precision(6);
  out << v;
  return out.str();
}

// the distance below which the exact margin-0 check decides (m); margin queries on the pair
// types the models use are accurate to about 3e-7 m
constexpr double kExactBelow = 1e-3;
// safety subtracted from distance bounds before a step is skipped (m)
constexpr double kSkipSafety = 1e-6;

const char* WarningName(int i) {
  switch (i) {
    case mjWARN_INERTIA:
      return "singular inertia";
    case mjWARN_CONTACTFULL:
      return "contact buffer full";
    case mjWARN_CNSTRFULL:
      return "constraint buffer full";
    case mjWARN_VGEOMFULL:
      return "visual geom buffer full";
    case mjWARN_BADQPOS:
      return "bad qpos";
    case mjWARN_BADQVEL:
      return "bad qvel";
    case mjWARN_BADQACC:
      return "bad qacc";
    case mjWARN_BADCTRL:
      return "bad ctrl";
    default:
      return "unknown warning";
  }
}

bool IsInstability(int i) {
  return i == mjWARN_BADQPOS || i == mjWARN_BADQVEL || i == mjWARN_BADQACC;
}

void CheckStd(const Eigen::VectorXd& v, const std::string& field, int dof) {
  if (v.size() != dof) {
    throw Error("Execute: noise field " + field + " has " + std::to_string(v.size()) +
                " values, expected " + std::to_string(dof));
  }
  for (int i = 0; i < dof; ++i) {
    if (!std::isfinite(v[i]) || v[i] < 0) {
      throw Error("Execute: noise field " + field + "[" + std::to_string(i) +
                  "] = " + Format(v[i]) + " must be finite and >= 0");
    }
  }
}

void CheckScalar(double v, const std::string& field) {
  if (!std::isfinite(v) || v < 0) {
    throw Error("Execute: noise field " + field + " = " + Format(v) + " must be finite and >= 0");
  }
}

void CheckShape(const Eigen::MatrixXd& x, int rows, int cols, const std::string& what) {
  if (x.rows() != rows || x.cols() != cols || !x.allFinite()) {
    throw Error("Execute: lqg field " + what + " is " + std::to_string(x.rows()) + " x " +
                std::to_string(x.cols()) + ", expected " + std::to_string(rows) + " x " +
                std::to_string(cols) + " finite values");
  }
}

// upper bound on the distance from `point` (in `body`'s frame) to any point of geom g, valid
// in every configuration of the hinges between body and g's body; 0 when g is not below body
double Reach(const mjModel* m, int body, const Eigen::Vector3d& point, int g) {
  const int b = m->geom_bodyid[g];
  if (b == body) {
    const Eigen::Vector3d p = Eigen::Map<const Eigen::Vector3d>(m->geom_pos + 3 * g);
    return (p - point).norm() + m->geom_rbound[g];
  }
  // the child of body on the way to b
  int c = b;
  while (c > 0 && m->body_parentid[c] != body) c = m->body_parentid[c];
  if (c <= 0) return 0;
  // the child's frame turns about its joint anchor, which is fixed in body's frame
  Eigen::Vector3d anchor_c = Eigen::Vector3d::Zero();
  if (m->body_jntnum[c] > 0) {
    anchor_c = Eigen::Map<const Eigen::Vector3d>(m->jnt_pos + 3 * m->body_jntadr[c]);
  }
  const Eigen::Vector3d pos = Eigen::Map<const Eigen::Vector3d>(m->body_pos + 3 * c);
  const mjtNum* q = m->body_quat + 4 * c;
  const Eigen::Vector3d anchor_in_body =
      pos + Eigen::Quaterniond(q[0], q[1], q[2], q[3]) * anchor_c;
  return (anchor_in_body - point).norm() + Reach(m, c, anchor_c, g);
}

}  // namespace

std::uint64_t RunSeed(std::uint64_t batch_seed, int index) {
  return SplitMix64(batch_seed + kGolden * (static_cast<std::uint64_t>(index) + 1));
}

int ExecutionResult::continuous_collisions() const {
  int n = 0;
  for (const ExecutionRun& r : runs) n += r.collided;
  return n;
}

int ExecutionResult::discrete_collisions() const {
  int n = 0;
  for (const ExecutionRun& r : runs) n += r.collided_discrete;
  return n;
}

struct Executor::Impl {
  const Robot& robot;
  const Trajectory nominal;  // copies: an Executor may outlive its arguments (not the robot)
  const NoiseModel noise;
  const LqgResult lqg;
  ExecutionSettings settings;

  ModelPtr physics{nullptr, mj_deleteModel};   // stepped model (timestep h)
  ModelPtr distance{nullptr, mj_deleteModel};  // margins = gaps = skip_distance
  double h = 0;                                // physics timestep (s)
  int n = 0;                                   // physics steps per waypoint interval
  int c = 0;                                   // physics steps per control step (n / substeps)
  int steps = 0;                               // physics steps of the whole trajectory
  int trace_every = 1;                         // steps between trace samples
  int dof = 0, T = 0, m = 0;
  bool encoders = false;

  std::vector<int> arm_qpos, arm_dof;
  std::vector<bool> arm_geom;   // (ngeom)
  internal::JointDrive drive;   // motors, held joints and implicit damping of `physics`
  std::vector<bool> act_arm;    // (nu) drives a planning-arm joint
  std::vector<int> other_qpos;  // every non-arm qpos index (to detect their motion)
  std::vector<int> arm_geoms;   // ids of the planning arm's collision geoms
  std::vector<int> arm_index;   // (ngeom) index into arm_geoms, -1 for other geoms
  Eigen::MatrixXd reach;        // (arm geoms x dof) bound on a geom point's distance from
                                // each joint axis: it moves <= reach |dq| (m/rad)

  // reference at each physics step
  Eigen::MatrixXd q_ref;                // (dof x steps + 1)
  Eigen::MatrixXd a_ref;                // (dof x steps) second differences of q_ref
  Eigen::MatrixXd p_ref;                // (3 x steps + 1) site position
  std::vector<Eigen::Vector3d> p_star;  // (J) nominal site positions at the control steps
  std::vector<Eigen::Matrix3d> R_star;  // (J) nominal site rotations

  // counts over a batch, for the log
  mutable std::atomic<long> total_steps{0}, total_exact{0}, total_queries{0};

  Impl(const Robot& r, const Trajectory& nom, const NoiseModel& nz, const LqgResult& l,
       const ExecutionSettings& s)
      : robot(r), nominal(nom), noise(nz), lqg(l), settings(s) {}

  void Validate() const;
  void Build();
  ExecutionRun Run(int index, mjData* d) const;
};

void Executor::Impl::Validate() const {
  const int dof = robot.dof();
  if (settings.runs < 1)
    throw Error("Execute: runs = " + std::to_string(settings.runs) + " must be >= 1");
  if (settings.threads < 0) {
    throw Error("Execute: threads = " + std::to_string(settings.threads) + " must be >= 0");
  }
  if (!(settings.trace_dt >= 0) || !std::isfinite(settings.trace_dt)) {
    throw Error("Execute: trace_dt = " + Format(settings.trace_dt) + " s must be finite and >= 0");
  }
  if (!(settings.skip_distance > 0) || !std::isfinite(settings.skip_distance)) {
    throw Error("Execute: skip_distance = " + Format(settings.skip_distance) +
                " m must be finite and > 0");
  }
  if (!(settings.hold_stiffness >= 0 && settings.hold_damping >= 0) ||
      !std::isfinite(settings.hold_stiffness) || !std::isfinite(settings.hold_damping)) {
    throw Error("Execute: hold_stiffness and hold_damping must be finite and >= 0");
  }
  const int T = nominal.size();
  if (T < 2)
    throw Error("Execute: nominal trajectory has " + std::to_string(T) +
                " waypoints, needs at least 2");
  if (!(nominal.dt > 0) || !std::isfinite(nominal.dt)) {
    throw Error("Execute: nominal trajectory dt = " + Format(nominal.dt) +
                " s must be finite and > 0");
  }
  if (static_cast<int>(nominal.qd.size()) != T || static_cast<int>(nominal.qdd.size()) != T) {
    throw Error("Execute: nominal trajectory has " + std::to_string(T) + " positions but " +
                std::to_string(nominal.qd.size()) + " velocities and " +
                std::to_string(nominal.qdd.size()) + " accelerations");
  }
  for (int t = 0; t < T; ++t) {
    if (nominal.q[t].size() != dof || nominal.qd[t].size() != dof || !nominal.q[t].allFinite() ||
        !nominal.qd[t].allFinite()) {
      throw Error("Execute: nominal waypoint " + std::to_string(t) + " has " +
                  std::to_string(nominal.q[t].size()) + " positions, expected " +
                  std::to_string(dof) + " finite values");
    }
  }
  CheckStd(noise.initial_position_std, "initial_position_std", dof);
  CheckStd(noise.initial_velocity_std, "initial_velocity_std", dof);
  CheckStd(noise.acceleration_psd, "acceleration_psd", dof);
  CheckScalar(noise.camera_position_std, "camera_position_std");
  CheckScalar(noise.camera_orientation_std, "camera_orientation_std");
  CheckScalar(noise.encoder_std, "encoder_std");

  if (lqg.substeps < 1) {
    throw Error("Execute: lqg has " + std::to_string(lqg.substeps) +
                " control steps per waypoint interval, expected at least 1");
  }
  const int J = (T - 1) * lqg.substeps + 1;
  if (lqg.control_steps() != J || static_cast<int>(lqg.K.size()) != J ||
      static_cast<int>(lqg.L.size()) != J - 1) {
    throw Error("Execute: lqg has " + std::to_string(lqg.control_steps()) + " covariances, " +
                std::to_string(lqg.K.size()) + " Kalman gains and " + std::to_string(lqg.L.size()) +
                " LQR gains for a trajectory of " + std::to_string(T) + " waypoints and " +
                std::to_string(lqg.substeps) +
                " control steps per interval (expected J = " + std::to_string(J) + ", J, J - 1)");
  }
  if (std::abs(lqg.dt - nominal.dt) > 1e-9 * nominal.dt) {
    throw Error("Execute: lqg dt = " + Format(lqg.dt) +
                " s differs from the trajectory's dt = " + Format(nominal.dt) + " s");
  }
  const int m = static_cast<int>(lqg.K[0].cols());
  if (m != 6 && m != 6 + dof) {
    throw Error("Execute: lqg has " + std::to_string(m) +
                " observation components, expected 6 "
                "(camera) or " +
                std::to_string(6 + dof) + " (camera and encoders)");
  }
  CheckShape(lqg.A, 2 * dof, 2 * dof, "A");
  CheckShape(lqg.B, 2 * dof, dof, "B");
  if (static_cast<int>(lqg.H.size()) != J) {
    throw Error("Execute: lqg has " + std::to_string(lqg.H.size()) +
                " observation matrices, expected " + std::to_string(J));
  }
  for (int j = 0; j < J; ++j) {
    CheckShape(lqg.K[j], 2 * dof, m, "K[" + std::to_string(j) + "]");
    CheckShape(lqg.H[j], m, 2 * dof, "H[" + std::to_string(j) + "]");
    if (j < J - 1) CheckShape(lqg.L[j], dof, 2 * dof, "L[" + std::to_string(j) + "]");
  }
}

void Executor::Impl::Build() {
  const mjModel* m0 = robot.model();
  dof = robot.dof();
  T = nominal.size();
  m = static_cast<int>(lqg.K[0].cols());
  encoders = m > 6;

  // physics timestep: the largest h <= the model's that divides the control step
  const int substeps = lqg.substeps;
  c = std::max(1, static_cast<int>(std::ceil(nominal.dt / substeps / m0->opt.timestep - 1e-9)));
  n = c * substeps;
  h = nominal.dt / n;
  steps = n * (T - 1);
  const double trace_dt = settings.trace_dt > 0 ? settings.trace_dt : nominal.dt / 4;
  trace_every = std::max(1, static_cast<int>(std::lround(trace_dt / h)));

  physics.reset(mj_copyModel(nullptr, m0));
  if (!physics) throw Error("Execute: mj_copyModel failed");
  physics->opt.timestep = h;
  if (!settings.contact_forces) physics->opt.disableflags |= mjDSBL_CONTACT;
  distance.reset(mj_copyModel(nullptr, m0));
  if (!distance) throw Error("Execute: mj_copyModel failed");
  for (int g = 0; g < m0->ngeom; ++g) {
    // margin = gap: contacts are reported up to the margin but never active
    distance->geom_margin[g] = settings.skip_distance;
    distance->geom_gap[g] = settings.skip_distance;
  }

  arm_qpos = robot.qpos_address();
  arm_dof = robot.dof_address();
  std::vector<bool> is_arm_dof(m0->nv, false), is_arm_qpos(m0->nq, false);
  for (int i = 0; i < dof; ++i) {
    is_arm_dof[arm_dof[i]] = true;
    is_arm_qpos[arm_qpos[i]] = true;
  }
  for (int q = 0; q < m0->nq; ++q) {
    if (!is_arm_qpos[q]) other_qpos.push_back(q);
  }
  arm_geom.resize(m0->ngeom);
  for (int g = 0; g < m0->ngeom; ++g) arm_geom[g] = robot.IsArmBody(m0->geom_bodyid[g]);

  // actuators: joint motors map ctrl to one dof through their gear
  drive = internal::MakeJointDrive(robot, physics.get());
  act_arm.assign(m0->nu, false);
  std::vector<int> arm_motors(m0->nv, 0);
  for (int a = 0; a < m0->nu; ++a) {
    if (drive.motor_dof[a] < 0) continue;
    act_arm[a] = is_arm_dof[drive.motor_dof[a]];
    ++arm_motors[drive.motor_dof[a]];
  }
  for (int i = 0; i < dof; ++i) {
    if (arm_motors[arm_dof[i]] != 1) {
      throw Error("Execute: arm joint " + robot.joint_names()[i] + " has " +
                  std::to_string(arm_motors[arm_dof[i]]) +
                  " joint motors (gain 1, no bias or dynamics), expected 1");
    }
  }

  // per-geom reach from every arm joint, for the bound that lets contact checks be skipped
  arm_index.assign(m0->ngeom, -1);
  for (int g = 0; g < m0->ngeom; ++g) {
    if (arm_geom[g] && (m0->geom_contype[g] || m0->geom_conaffinity[g])) {
      arm_index[g] = static_cast<int>(arm_geoms.size());
      arm_geoms.push_back(g);
    }
  }
  reach = Eigen::MatrixXd::Zero(arm_geoms.size(), dof);
  for (int i = 0; i < dof; ++i) {
    int joint = -1;
    for (int j = 0; j < m0->njnt; ++j) {
      if (m0->jnt_qposadr[j] == arm_qpos[i]) joint = j;
    }
    const int body = m0->jnt_bodyid[joint];
    const Eigen::Vector3d anchor = Eigen::Map<const Eigen::Vector3d>(m0->jnt_pos + 3 * joint);
    for (size_t k = 0; k < arm_geoms.size(); ++k)
      reach(k, i) = Reach(m0, body, anchor, arm_geoms[k]);
  }

  // reference positions at the step times, waypoints exact
  q_ref.resize(dof, steps + 1);
  for (int k = 0; k <= steps; ++k) {
    if (k % n == 0) {
      q_ref.col(k) = nominal.q[k / n];
    } else {
      q_ref.col(k) = Sample(nominal, k * h).q;
    }
  }
  // accelerations that semi-implicit euler turns into exactly q_ref: v_k = (q_k - q_{k-1}) / h
  a_ref.resize(dof, steps);
  Eigen::VectorXd v_prev = nominal.qd[0];
  for (int k = 0; k < steps; ++k) {
    const Eigen::VectorXd v_next = (q_ref.col(k + 1) - q_ref.col(k)) / h;
    a_ref.col(k) = (v_next - v_prev) / h;
    v_prev = v_next;
  }
  DataPtr scratch = robot.MakeData();
  p_ref.resize(3, steps + 1);
  for (int k = 0; k <= steps; ++k) {
    p_ref.col(k) = robot.EndEffectorPose(scratch.get(), q_ref.col(k)).translation();
  }
  // control step j is physics step j c
  for (int j = 0; j < lqg.control_steps(); ++j) {
    const Eigen::Isometry3d X_WE = robot.EndEffectorPose(scratch.get(), q_ref.col(j * c));
    p_star.push_back(X_WE.translation());
    R_star.push_back(X_WE.rotation());
  }
}

namespace {

// the first arm contact found by the last mj_collision on d
struct ContactScan {
  bool contact = false;
  int geom1 = -1, geom2 = -1;  // arm geom first
};

// the first arm contact of a margin-0 collision pass (every listed contact counts)
ContactScan ScanExact(const mjData* d, const std::vector<bool>& arm_geom) {
  ContactScan s;
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& c = d->contact[i];
    const bool a1 = arm_geom[c.geom1], a2 = arm_geom[c.geom2];
    if (!a1 && !a2) continue;
    s.contact = true;
    s.geom1 = a1 ? c.geom1 : c.geom2;
    s.geom2 = a1 ? c.geom2 : c.geom1;
    return s;
  }
  return s;
}

std::string GeomName(const mjModel* m, int g) {
  const char* name = mj_id2name(m, mjOBJ_GEOM, g);
  return name ? std::string(name) : "geom" + std::to_string(g);
}

}  // namespace

ExecutionRun Executor::Impl::Run(int index, mjData* d) const {
  const mjModel* mp = physics.get();
  const int nv = mp->nv;
  ExecutionRun run;
  run.index = index;
  run.seed = RunSeed(settings.seed, index);
  std::mt19937_64 rng(run.seed);
  std::normal_distribution<double> normal(0.0, 1.0);

  // initial state: home pose, the arm at q*_0 and qd*_0 plus noise
  // the state only (mj_resetData would clear the whole arena, megabytes, at every run); every
  // other field is recomputed from it at each step, so runs do not depend on earlier ones
  d->time = 0;
  mju_copy(d->qpos, robot.home_qpos().data(), mp->nq);
  mju_zero(d->qvel, mp->nv);
  mju_zero(d->act, mp->na);
  mju_zero(d->ctrl, mp->nu);
  mju_zero(d->qfrc_applied, mp->nv);
  mju_zero(d->xfrc_applied, 6 * mp->nbody);
  mju_zero(d->qacc, mp->nv);
  mju_zero(d->qacc_warmstart, mp->nv);
  for (int b = 0; b < mp->nbody; ++b) {
    const int id = mp->body_mocapid[b];
    if (id < 0) continue;
    mju_copy3(d->mocap_pos + 3 * id, mp->body_pos + 3 * b);
    mju_copy4(d->mocap_quat + 4 * id, mp->body_quat + 4 * b);
  }
  for (int i = 0; i < mjNWARNING; ++i) d->warning[i].number = 0;
  for (int i = 0; i < dof; ++i) {
    d->qpos[arm_qpos[i]] = nominal.q[0][i] + noise.initial_position_std[i] * normal(rng);
  }
  for (int i = 0; i < dof; ++i) {
    d->qvel[arm_dof[i]] = nominal.qd[0][i] + noise.initial_velocity_std[i] * normal(rng);
  }

  Eigen::VectorXd obs_std(m);
  obs_std.head(3).setConstant(noise.camera_position_std);
  obs_std.segment(3, 3).setConstant(noise.camera_orientation_std);
  if (encoders) obs_std.tail(dof).setConstant(noise.encoder_std);
  Eigen::VectorXd w_std(dof);
  for (int i = 0; i < dof; ++i) w_std[i] = std::sqrt(noise.acceleration_psd[i] / h);

  Eigen::VectorXd xh = Eigen::VectorXd::Zero(2 * dof);  // filter estimate of the deviation
  Eigen::VectorXd u = Eigen::VectorXd::Zero(dof);       // feedback held over the interval
  Eigen::VectorXd q(dof), qd(dof), zb(m);
  Eigen::VectorXd a(nv), f(nv), Ma(nv);
  std::vector<int> warning_count(mjNWARNING, 0);
  bool unstable = false;

  // state of the distance bound that lets contact checks be skipped: at anchor_q, arm geom k
  // was at least env[k] from every other geom and self[k] from every arm geom
  bool anchor_valid = false, near = false;
  Eigen::VectorXd anchor_q(dof), dq(dof);
  std::vector<double> anchor_other(other_qpos.size());
  const int ng = static_cast<int>(arm_geoms.size());
  Eigen::VectorXd env(ng), self(ng), moved(ng);

  long stats_exact = 0, stats_checks = 0, stats_queries = 0, stats_steps = 0;
  auto collect_warnings = [&]() {
    for (int i = 0; i < mjNWARNING; ++i) {
      if (d->warning[i].number > 0) {
        warning_count[i] += d->warning[i].number;
        d->warning[i].number = 0;
        if (IsInstability(i)) unstable = true;
      }
    }
  };
  // margin-0 contacts of the current kinematics (d's own ones if contacts are simulated)
  auto exact_check = [&]() {
    ++stats_exact;
    if (!settings.contact_forces) {
      mj_collision(robot.model(), d);
      const ContactScan s = ScanExact(d, arm_geom);
      d->ncon = 0;  // the step's constraints were made without contacts; keep it so
      return s;
    }
    return ScanExact(d, arm_geom);
  };
  auto contact_check = [&]() {
    if (settings.contact_forces || !settings.skip_free_steps) return exact_check();
    if (anchor_valid) {
      bool others_moved = false;
      for (size_t j = 0; j < other_qpos.size(); ++j) {
        if (d->qpos[other_qpos[j]] != anchor_other[j]) others_moved = true;
      }
      if (!others_moved) {
        // geom k has moved at most moved[k]; two arm geoms approach by at most the sum
        for (int i = 0; i < dof; ++i) dq[i] = std::abs(d->qpos[arm_qpos[i]] - anchor_q[i]);
        moved.noalias() = reach * dq;
        const double most = moved.maxCoeff();
        bool free = true;
        for (int k = 0; k < ng && free; ++k) {
          free = moved[k] < env[k] - kSkipSafety && moved[k] + most < self[k] - kSkipSafety;
        }
        if (free) return ContactScan{};
      }
    }
    ++stats_checks;
    if (near) {
      const ContactScan s = exact_check();
      if (s.contact) {
        anchor_valid = false;
        return s;
      }
    }
    // signed distances up to skip_distance of every arm geom
    ++stats_queries;
    mj_collision(distance.get(), d);
    env.setConstant(settings.skip_distance);
    self.setConstant(settings.skip_distance);
    for (int c = 0; c < d->ncon; ++c) {
      const mjContact& con = d->contact[c];
      const int k1 = arm_index[con.geom1], k2 = arm_index[con.geom2];
      if (k1 >= 0 && k2 >= 0) {
        self[k1] = std::min(self[k1], con.dist);
        self[k2] = std::min(self[k2], con.dist);
      } else if (k1 >= 0) {
        env[k1] = std::min(env[k1], con.dist);
      } else if (k2 >= 0) {
        env[k2] = std::min(env[k2], con.dist);
      }
    }
    d->ncon = 0;
    anchor_valid = true;
    for (int i = 0; i < dof; ++i) anchor_q[i] = d->qpos[arm_qpos[i]];
    for (size_t j = 0; j < other_qpos.size(); ++j) anchor_other[j] = d->qpos[other_qpos[j]];
    const bool was_near = near;
    near = std::min(env.minCoeff(), self.minCoeff()) < kExactBelow;
    if (near) {
      anchor_valid = false;
      return was_near ? ContactScan{} : exact_check();
    }
    return ContactScan{};
  };

  run.end_time = steps * h;
  for (int k = 0;; ++k) {
    // positions, velocities, inertia, bias and passive forces (and contacts, if simulated)
    mj_step1(mp, d);
    ++stats_steps;
    collect_warnings();
    if (unstable) {
      run.end_time = k * h;
      break;
    }
    const double time = k * h;
    const bool at_waypoint = k % n == 0;
    const int t = k / n;
    const bool at_control = k % c == 0;
    const int j = k / c;  // control step
    for (int i = 0; i < dof; ++i) {
      q[i] = d->qpos[arm_qpos[i]];
      qd[i] = d->qvel[arm_dof[i]];
    }
    const Eigen::Map<const Eigen::Vector3d> p_WE(d->site_xpos + 3 * robot.end_effector_site());
    run.max_position_error = std::max(run.max_position_error, (q - q_ref.col(k)).norm());
    run.max_end_effector_error = std::max(run.max_end_effector_error, (p_WE - p_ref.col(k)).norm());
    if (k % trace_every == 0) run.end_effector_trace.push_back(p_WE);

    // collisions: continuous at every step, discrete at waypoints
    const ContactScan contact = contact_check();
    if (contact.contact && !run.collided) {
      run.collided = true;
      run.first_collision_time = time;
      run.first_collision_geoms = {GeomName(mp, contact.geom1), GeomName(mp, contact.geom2)};
    }

    if (at_waypoint) {
      if (contact.contact) {
        if (!run.collided_discrete) run.first_collision_waypoint = t;
        run.collided_discrete = true;
        run.colliding_waypoints.push_back(t);
      }
      Eigen::VectorXd deviation(2 * dof);
      deviation << q - nominal.q[t], qd - nominal.qd[t];
      run.waypoint_deviation.push_back(deviation);
    }
    if (at_control) {
      // kalman filter on the observation of the true state
      if (j >= 1) {
        const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> R_WE(
            d->site_xmat + 9 * robot.end_effector_site());
        const Eigen::AngleAxisd rotation(Eigen::Matrix3d(R_WE * R_star[j].transpose()));
        zb.head(3) = p_WE - p_star[j];
        zb.segment(3, 3) = rotation.angle() * rotation.axis();
        if (encoders) zb.tail(dof) = q - q_ref.col(k);
        for (int i = 0; i < m; ++i) zb[i] += obs_std[i] * normal(rng);
        const Eigen::VectorXd prior = lqg.A * xh + lqg.B * u;
        xh = prior + lqg.K[j] * (zb - lqg.H[j] * prior);
      }
      if (at_waypoint) run.waypoint_estimate.push_back(xh);
      if (j < lqg.control_steps() - 1) u = lqg.L[j] * xh;
    }
    if (k == steps || (run.collided && settings.stop_at_first_collision)) {
      run.end_time = time;
      break;
    }

    // computed torque: (M + h D) a + bias - passive, through the motors
    a.setZero();
    for (int i = 0; i < dof; ++i) a[arm_dof[i]] = a_ref(i, k) + u[i];
    for (const internal::JointDrive::Hold& j : drive.hold) {
      a[j.dof] = settings.hold_stiffness * (j.home - d->qpos[j.qpos]) -
                 settings.hold_damping * d->qvel[j.dof];
    }
    mj_mulM(mp, d, Ma.data(), a.data());
    const Eigen::VectorXd& hd = drive.implicit_damping;
    for (int v = 0; v < nv; ++v) f[v] = Ma[v] + hd[v] * a[v] + d->qfrc_bias[v] - d->qfrc_passive[v];
    bool saturated = false;
    for (int i = 0; i < mp->nu; ++i) {
      if (drive.motor_dof[i] < 0) {
        d->ctrl[i] = 0;
        continue;
      }
      double c = f[drive.motor_dof[i]] / drive.motor_gear[i];
      if (mp->actuator_ctrllimited[i]) {
        const double lo = mp->actuator_ctrlrange[2 * i], hi = mp->actuator_ctrlrange[2 * i + 1];
        if (c < lo || c > hi) {
          c = std::clamp(c, lo, hi);
          if (act_arm[i]) saturated = true;
        }
      }
      d->ctrl[i] = c;
    }
    run.saturated_steps += saturated;

    // process noise: the generalized force that realizes acceleration w
    a.setZero();
    for (int i = 0; i < dof; ++i) a[arm_dof[i]] = w_std[i] * normal(rng);
    mj_mulM(mp, d, Ma.data(), a.data());
    for (int v = 0; v < nv; ++v) d->qfrc_applied[v] = Ma[v] + hd[v] * a[v];

    mj_step2(mp, d);
    collect_warnings();
    if (unstable) {
      run.end_time = (k + 1) * h;
      break;
    }
  }
  (void)stats_checks;
  total_steps += stats_steps;
  total_exact += stats_exact;
  total_queries += stats_queries;
  for (int i = 0; i < mjNWARNING; ++i) {
    if (warning_count[i] > 0) {
      std::string text =
          std::string(WarningName(i)) + " (" + std::to_string(warning_count[i]) + "x)";
      if (IsInstability(i)) text += ": the simulation went unstable, the run stopped";
      run.warnings.push_back(text);
    }
  }
  return run;
}

Executor::Executor(const Robot& robot, const Trajectory& nominal, const NoiseModel& noise,
                   const LqgResult& lqg, const ExecutionSettings& settings)
    : impl_(std::make_unique<Impl>(robot, nominal, noise, lqg, settings)) {
  impl_->Validate();
  impl_->Build();
}

Executor::~Executor() = default;

DataPtr Executor::MakeData() const {
  DataPtr d(mj_makeData(impl_->physics.get()), mj_deleteData);
  if (!d) throw Error("Executor::MakeData: mj_makeData failed");
  mju_copy(d->qpos, impl_->robot.home_qpos().data(), impl_->physics->nq);
  return d;
}

ExecutionRun Executor::RunOne(int index, mjData* d) const {
  if (index < 0) throw Error("Executor::RunOne: index " + std::to_string(index) + " must be >= 0");
  return impl_->Run(index, d);
}

const mjModel* Executor::physics_model() const { return impl_->physics.get(); }
double Executor::physics_timestep() const { return impl_->h; }
int Executor::steps_per_waypoint() const { return impl_->n; }
double Executor::trace_dt() const { return impl_->trace_every * impl_->h; }

ExecutionResult Executor::RunBatch(const ExecutionProgress& progress) const {
  const ExecutionSettings& s = impl_->settings;
  const auto start = std::chrono::steady_clock::now();
  const int threads = internal::ThreadCount(s.threads, s.runs);
  ExecutionResult out;
  out.physics_timestep = impl_->h;
  out.trace_dt = trace_dt();
  out.dt = impl_->nominal.dt;
  out.runs.resize(s.runs);
  impl_->total_steps = impl_->total_exact = impl_->total_queries = 0;
  std::function<void(long)> report;
  if (progress) report = [&](long done) { progress(static_cast<int>(done), s.runs); };
  internal::ParallelFor(
      s.runs, threads, 1, [&] { return MakeData(); },
      [&](DataPtr& d, long i) { out.runs[i] = impl_->Run(static_cast<int>(i), d.get()); }, report);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  int unstable = 0;
  for (const ExecutionRun& r : out.runs) unstable += !r.warnings.empty();
  spdlog::info(
      "execute: {} runs on {} threads in {:.2f} s: continuous {}/{}, discrete {}/{}, "
      "{} runs with MuJoCo warnings",
      s.runs, threads, out.seconds, out.continuous_collisions(), s.runs,
      out.discrete_collisions(), s.runs, unstable);
  const double steps = std::max(1L, impl_->total_steps.load());
  spdlog::debug(
      "execute: {} physics steps; margin-0 contact checks at {:.1f}% of them, distance "
      "queries at {:.1f}%",
      impl_->total_steps.load(), 100 * impl_->total_exact / steps,
      100 * impl_->total_queries / steps);
  return out;
}

ExecutionResult Execute(const Robot& robot, const Trajectory& nominal, const NoiseModel& noise,
                        const LqgResult& lqg, const ExecutionSettings& settings,
                        const ExecutionProgress& progress) {
  const Executor executor(robot, nominal, noise, lqg, settings);
  return executor.RunBatch(progress);
}

}  // namespace pchekov
