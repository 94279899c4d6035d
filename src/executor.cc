#include "pchekov/executor.h"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <functional>
#include <cmath>
#include <limits>
#include <random>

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

void CheckShape(const Eigen::MatrixXd& x, int rows, int cols, const std::string& what) {
  if (x.rows() != rows || x.cols() != cols || !x.allFinite()) {
    throw Error(fmt::format("Execute: lqg field {} is {} x {}, expected {} x {} finite values",
                            what, x.rows(), x.cols(), rows, cols));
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

  // each uncertain obstacle's parent frame at home, to move the body in world terms
  std::vector<Eigen::Quaterniond> obstacle_parent;  // (robot.uncertain_obstacles()) X_WP

  // counts over a batch, for the log
  mutable std::atomic<long> total_steps{0}, total_exact{0}, total_queries{0};

  Impl(const Robot& r, const Trajectory& nom, const NoiseModel& nz, const LqgResult& l,
       const ExecutionSettings& s)
      : robot(r), nominal(nom), noise(nz), lqg(l), settings(s) {}

  void Validate() const;
  void Build();
  ExecutionRun Run(int index, mjData* d) const;
  // a copy of `physics` with the uncertain obstacles at the run's draw (recorded in run)
  ModelPtr ShiftedPhysics(ExecutionRun& run) const;
};

void Executor::Impl::Validate() const {
  const int dof = robot.dof();
  if (settings.runs < 1) throw Error(fmt::format("Execute: runs = {} must be >= 1", settings.runs));
  if (!(settings.trace_dt >= 0) || !std::isfinite(settings.trace_dt)) {
    throw Error(
        fmt::format("Execute: trace_dt = {:g} s must be finite and >= 0", settings.trace_dt));
  }
  if (!(settings.skip_distance > 0) || !std::isfinite(settings.skip_distance)) {
    throw Error(fmt::format("Execute: skip_distance = {:g} m must be finite and > 0",
                            settings.skip_distance));
  }
  if (!(settings.hold_stiffness >= 0 && settings.hold_damping >= 0) ||
      !std::isfinite(settings.hold_stiffness) || !std::isfinite(settings.hold_damping)) {
    throw Error("Execute: hold_stiffness and hold_damping must be finite and >= 0");
  }
  CheckTrajectory(nominal, dof, "Execute");
  const int T = nominal.size();
  noise.Validate(dof, "Execute", /*allow_zero_camera=*/true);

  if (lqg.substeps < 1) {
    throw Error(
        fmt::format("Execute: lqg has {} control steps per waypoint interval, expected at least 1",
                    lqg.substeps));
  }
  const int J = (T - 1) * lqg.substeps + 1;
  if (lqg.control_steps() != J || static_cast<int>(lqg.K.size()) != J ||
      static_cast<int>(lqg.L.size()) != J - 1) {
    throw Error(fmt::format(
        "Execute: lqg has {} covariances, {} Kalman gains and {} LQR gains for a trajectory of "
        "{} waypoints and {} control steps per interval (expected J = {}, J, J - 1)",
        lqg.control_steps(), lqg.K.size(), lqg.L.size(), T, lqg.substeps, J));
  }
  if (std::abs(lqg.dt - nominal.dt) > 1e-9 * nominal.dt) {
    throw Error(fmt::format("Execute: lqg dt = {:g} s differs from the trajectory's dt = {:g} s",
                            lqg.dt, nominal.dt));
  }
  const int m = static_cast<int>(lqg.K[0].cols());
  if (m != 6 && m != 6 + dof) {
    throw Error(
        fmt::format("Execute: lqg has {} observation components, expected 6 (camera) or "
                    "{} (camera and encoders)",
                    m, 6 + dof));
  }
  CheckShape(lqg.A, 2 * dof, 2 * dof, "A");
  CheckShape(lqg.B, 2 * dof, dof, "B");
  if (static_cast<int>(lqg.H.size()) != J) {
    throw Error(
        fmt::format("Execute: lqg has {} observation matrices, expected {}", lqg.H.size(), J));
  }
  for (int j = 0; j < J; ++j) {
    CheckShape(lqg.K[j], 2 * dof, m, fmt::format("K[{}]", j));
    CheckShape(lqg.H[j], m, 2 * dof, fmt::format("H[{}]", j));
    if (j < J - 1) CheckShape(lqg.L[j], dof, 2 * dof, fmt::format("L[{}]", j));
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
      throw Error(fmt::format(
          "Execute: arm joint {} has {} joint motors (gain 1, no bias or dynamics), expected 1",
          robot.joint_names()[i], arm_motors[arm_dof[i]]));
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
  mj_kinematics(m0, scratch.get());
  for (const UncertainObstacle& o : robot.uncertain_obstacles()) {
    const mjtNum* x = scratch->xquat + 4 * m0->body_parentid[o.body];
    obstacle_parent.emplace_back(x[0], x[1], x[2], x[3]);
  }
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
  return name ? std::string(name) : fmt::format("geom{}", g);
}

// the standard normal draws of one run, in the order the run makes them
class NormalDraws {
 public:
  explicit NormalDraws(std::uint64_t seed) : rng_(seed) {}
  double operator()() { return normal_(rng_); }

 private:
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

// d at the home pose, at rest. The state only (mj_resetData would clear the whole arena,
// megabytes, at every run); every other field is recomputed from it at each step, so runs do
// not depend on earlier ones
void ResetToHome(const mjModel* mp, mjData* d, const Eigen::VectorXd& home_qpos) {
  d->time = 0;
  mju_copy(d->qpos, home_qpos.data(), mp->nq);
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
}

// the arm at q*_0 and qd*_0 plus the initial state noise (positions drawn first)
void DrawInitialArmState(mjData* d, const Trajectory& nominal, const NoiseModel& noise,
                         const std::vector<int>& arm_qpos, const std::vector<int>& arm_dof,
                         NormalDraws& normal) {
  const int dof = static_cast<int>(arm_qpos.size());
  for (int i = 0; i < dof; ++i) {
    d->qpos[arm_qpos[i]] = nominal.q[0][i] + noise.initial_position_std[i] * normal();
  }
  for (int i = 0; i < dof; ++i) {
    d->qvel[arm_dof[i]] = nominal.qd[0][i] + noise.initial_velocity_std[i] * normal();
  }
}

// MuJoCo's warnings over a run
class WarningTally {
 public:
  // adds d's warnings and clears them; true once one of them meant instability
  bool Collect(mjData* d) {
    for (int i = 0; i < mjNWARNING; ++i) {
      if (d->warning[i].number > 0) {
        count_[i] += d->warning[i].number;
        d->warning[i].number = 0;
        if (IsInstability(i)) unstable_ = true;
      }
    }
    return unstable_;
  }

  std::vector<std::string> Texts() const {
    std::vector<std::string> texts;
    for (int i = 0; i < mjNWARNING; ++i) {
      if (count_[i] > 0) {
        std::string text = fmt::format("{} ({}x)", WarningName(i), count_[i]);
        if (IsInstability(i)) text += ": the simulation went unstable, the run stopped";
        texts.push_back(text);
      }
    }
    return texts;
  }

 private:
  std::vector<int> count_ = std::vector<int>(mjNWARNING, 0);
  bool unstable_ = false;
};

// what a run's contact checks read from the executor
struct ContactModel {
  const mjModel* exact;               // margin 0 (the robot's model)
  const mjModel* distance;            // margins = gaps = skip_distance
  const std::vector<bool>& arm_geom;  // (ngeom)
  const std::vector<int>& arm_index;  // (ngeom) index into the arm's collision geoms, or -1
  const Eigen::MatrixXd& reach;       // (arm collision geoms x dof), see Executor::Impl
  const std::vector<int>& arm_qpos;
  const std::vector<int>& other_qpos;
  const ExecutionSettings& settings;
};

// The arm's contacts at each step. With skip_free_steps (and no contact forces) a distance
// bound lets checks be skipped: at anchor_q, arm geom k was at least env[k] from every other
// geom and self[k] from every arm geom, and it has moved at most reach |q - anchor_q| since.
class ContactMonitor {
 public:
  explicit ContactMonitor(const ContactModel& model)
      : m_(model),
        dof_(static_cast<int>(model.arm_qpos.size())),
        ng_(static_cast<int>(model.reach.rows())),
        anchor_q_(dof_),
        dq_(dof_),
        anchor_other_(model.other_qpos.size()),
        env_(ng_),
        self_(ng_),
        moved_(ng_) {}

  // the first arm contact at d's kinematics (none where the bound proves the arm free)
  ContactScan Check(mjData* d) {
    if (m_.settings.contact_forces || !m_.settings.skip_free_steps) return Exact(d);
    if (anchor_valid_ && ProvenFree(d)) return ContactScan{};
    if (near_) {
      const ContactScan s = Exact(d);
      if (s.contact) {
        anchor_valid_ = false;
        return s;
      }
    }
    QueryDistances(d);
    const bool was_near = near_;
    near_ = std::min(env_.minCoeff(), self_.minCoeff()) < kExactBelow;
    if (near_) {
      anchor_valid_ = false;
      return was_near ? ContactScan{} : Exact(d);
    }
    return ContactScan{};
  }

  long exact_checks() const { return exact_checks_; }
  long distance_queries() const { return distance_queries_; }

 private:
  // margin-0 contacts of the current kinematics (d's own ones if contacts are simulated)
  ContactScan Exact(mjData* d) {
    ++exact_checks_;
    if (!m_.settings.contact_forces) {
      mj_collision(m_.exact, d);
      const ContactScan s = ScanExact(d, m_.arm_geom);
      d->ncon = 0;  // the step's constraints were made without contacts; keep it so
      return s;
    }
    return ScanExact(d, m_.arm_geom);
  }

  // the other joints still at the anchor, and every arm geom too far from the others to touch
  // them: geom k has moved at most moved[k]; two arm geoms approach by at most the sum
  bool ProvenFree(const mjData* d) {
    bool others_moved = false;
    for (size_t j = 0; j < m_.other_qpos.size(); ++j) {
      if (d->qpos[m_.other_qpos[j]] != anchor_other_[j]) others_moved = true;
    }
    if (others_moved) return false;
    for (int i = 0; i < dof_; ++i) dq_[i] = std::abs(d->qpos[m_.arm_qpos[i]] - anchor_q_[i]);
    moved_.noalias() = m_.reach * dq_;
    const double most = moved_.maxCoeff();
    bool free = true;
    for (int k = 0; k < ng_ && free; ++k) {
      free = moved_[k] < env_[k] - kSkipSafety && moved_[k] + most < self_[k] - kSkipSafety;
    }
    return free;
  }

  // signed distances up to skip_distance of every arm geom, and the anchor they hold at
  void QueryDistances(mjData* d) {
    ++distance_queries_;
    mj_collision(m_.distance, d);
    env_.setConstant(m_.settings.skip_distance);
    self_.setConstant(m_.settings.skip_distance);
    for (int c = 0; c < d->ncon; ++c) {
      const mjContact& con = d->contact[c];
      const int k1 = m_.arm_index[con.geom1], k2 = m_.arm_index[con.geom2];
      if (k1 >= 0 && k2 >= 0) {
        self_[k1] = std::min(self_[k1], con.dist);
        self_[k2] = std::min(self_[k2], con.dist);
      } else if (k1 >= 0) {
        env_[k1] = std::min(env_[k1], con.dist);
      } else if (k2 >= 0) {
        env_[k2] = std::min(env_[k2], con.dist);
      }
    }
    d->ncon = 0;
    anchor_valid_ = true;
    for (int i = 0; i < dof_; ++i) anchor_q_[i] = d->qpos[m_.arm_qpos[i]];
    for (size_t j = 0; j < m_.other_qpos.size(); ++j) {
      anchor_other_[j] = d->qpos[m_.other_qpos[j]];
    }
  }

  const ContactModel m_;
  const int dof_, ng_;
  bool anchor_valid_ = false, near_ = false;
  Eigen::VectorXd anchor_q_, dq_;
  std::vector<double> anchor_other_;
  Eigen::VectorXd env_, self_, moved_;
  long exact_checks_ = 0, distance_queries_ = 0;
};

// LQG-MP's Kalman filter and LQR feedback over a run, on the deviation from the nominal
class LqgController {
 public:
  LqgController(const LqgResult& lqg, const NoiseModel& noise, int dof)
      : lqg_(lqg),
        obs_std_(lqg.K[0].cols()),
        xh_(Eigen::VectorXd::Zero(2 * dof)),
        u_(Eigen::VectorXd::Zero(dof)) {
    obs_std_.head(3).setConstant(noise.camera_position_std);
    obs_std_.segment(3, 3).setConstant(noise.camera_orientation_std);
    if (obs_std_.size() > 6) obs_std_.tail(dof).setConstant(noise.encoder_std);
  }

  // the filter's update at control step j >= 1 on the observation z of the true state, to
  // which the observation noise is added
  void Filter(int j, Eigen::VectorXd& z, NormalDraws& normal) {
    for (int i = 0; i < z.size(); ++i) z[i] += obs_std_[i] * normal();
    const Eigen::VectorXd prior = lqg_.A * xh_ + lqg_.B * u_;
    xh_ = prior + lqg_.K[j] * (z - lqg_.H[j] * prior);
  }

  // the feedback held over control step j (none after the last)
  void Control(int j) {
    if (j < lqg_.control_steps() - 1) u_ = lqg_.L[j] * xh_;
  }

  const Eigen::VectorXd& estimate() const { return xh_; }
  const Eigen::VectorXd& feedback() const { return u_; }

 private:
  const LqgResult& lqg_;
  Eigen::VectorXd obs_std_;  // (m)
  Eigen::VectorXd xh_;       // filter estimate of the deviation
  Eigen::VectorXd u_;        // feedback held over the interval
};

// the arm's joint positions and velocities in d
void ReadArm(const mjData* d, const std::vector<int>& arm_qpos, const std::vector<int>& arm_dof,
             Eigen::VectorXd& q, Eigen::VectorXd& qd) {
  for (int i = 0; i < q.size(); ++i) {
    q[i] = d->qpos[arm_qpos[i]];
    qd[i] = d->qvel[arm_dof[i]];
  }
}

// the largest tracking errors so far and, when `trace`, the end effector's position
void RecordTracking(const Eigen::VectorXd& q, const Eigen::Ref<const Eigen::VectorXd>& q_ref,
                    const Eigen::Vector3d& p_WE, const Eigen::Ref<const Eigen::VectorXd>& p_ref,
                    bool trace, ExecutionRun& run) {
  run.max_position_error = std::max(run.max_position_error, (q - q_ref).norm());
  run.max_end_effector_error = std::max(run.max_end_effector_error, (p_WE - p_ref).norm());
  if (trace) run.end_effector_trace.push_back(p_WE);
}

// the observation of the true state as a deviation from a control step's nominal: the end
// effector's position and rotation vector, then (with encoders) the joint positions' deviation
void Observe(const mjData* d, int site, const Eigen::Vector3d& p_star,
             const Eigen::Matrix3d& R_star, const Eigen::VectorXd& joint_deviation,
             Eigen::VectorXd& z) {
  const Eigen::Map<const Eigen::Vector3d> p_WE(d->site_xpos + 3 * site);
  const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> R_WE(d->site_xmat +
                                                                            9 * site);
  const Eigen::AngleAxisd rotation(Eigen::Matrix3d(R_WE * R_star.transpose()));
  z.head(3) = p_WE - p_star;
  z.segment(3, 3) = rotation.angle() * rotation.axis();
  if (z.size() > 6) z.tail(joint_deviation.size()) = joint_deviation;
}

// a first collision (continuous, at every step; discrete, at waypoint t >= 0) into the run
void RecordContact(const ContactScan& contact, double time, int waypoint, const mjModel* mp,
                   ExecutionRun& run) {
  if (contact.contact && !run.collided) {
    run.collided = true;
    run.first_collision_time = time;
    run.first_collision_geoms = {GeomName(mp, contact.geom1), GeomName(mp, contact.geom2)};
  }
  if (waypoint >= 0 && contact.contact) {
    if (!run.collided_discrete) run.first_collision_waypoint = waypoint;
    run.collided_discrete = true;
    run.colliding_waypoints.push_back(waypoint);
  }
}

// the deviation from waypoint t's nominal state
Eigen::VectorXd Deviation(const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                          const Trajectory& nominal, int t) {
  Eigen::VectorXd deviation(2 * q.size());
  deviation << q - nominal.q[t], qd - nominal.qd[t];
  return deviation;
}

// the physics step's forces through the joint motors: computed torque and process noise
class ArmDrive {
 public:
  ArmDrive(const mjModel* mp, const internal::JointDrive& drive, const std::vector<int>& arm_dof,
           const std::vector<bool>& act_arm, const ExecutionSettings& settings,
           const NoiseModel& noise, double h)
      : mp_(mp),
        drive_(drive),
        arm_dof_(arm_dof),
        act_arm_(act_arm),
        settings_(settings),
        w_std_(arm_dof.size()),
        a_(mp->nv),
        f_(mp->nv),
        Ma_(mp->nv) {
    for (int i = 0; i < w_std_.size(); ++i) w_std_[i] = std::sqrt(noise.acceleration_psd[i] / h);
  }

  // ctrl for the arm's acceleration a_ref + u (the other joints held at home by a pd law):
  // (M + h D) a + bias - passive, through the motors; true when an arm motor saturates
  bool ComputedTorque(mjData* d, const Eigen::MatrixXd& a_ref, int k, const Eigen::VectorXd& u) {
    const int nv = mp_->nv;
    a_.setZero();
    for (int i = 0; i < static_cast<int>(arm_dof_.size()); ++i) {
      a_[arm_dof_[i]] = a_ref(i, k) + u[i];
    }
    for (const internal::JointDrive::Hold& j : drive_.hold) {
      a_[j.dof] = settings_.hold_stiffness * (j.home - d->qpos[j.qpos]) -
                  settings_.hold_damping * d->qvel[j.dof];
    }
    mj_mulM(mp_, d, Ma_.data(), a_.data());
    const Eigen::VectorXd& hd = drive_.implicit_damping;
    for (int v = 0; v < nv; ++v) {
      f_[v] = Ma_[v] + hd[v] * a_[v] + d->qfrc_bias[v] - d->qfrc_passive[v];
    }
    bool saturated = false;
    for (int i = 0; i < mp_->nu; ++i) {
      if (drive_.motor_dof[i] < 0) {
        d->ctrl[i] = 0;
        continue;
      }
      double c = f_[drive_.motor_dof[i]] / drive_.motor_gear[i];
      if (mp_->actuator_ctrllimited[i]) {
        const double lo = mp_->actuator_ctrlrange[2 * i], hi = mp_->actuator_ctrlrange[2 * i + 1];
        if (c < lo || c > hi) {
          c = std::clamp(c, lo, hi);
          if (act_arm_[i]) saturated = true;
        }
      }
      d->ctrl[i] = c;
    }
    return saturated;
  }

  // process noise: the generalized force that realizes a random arm acceleration w
  void ProcessNoise(mjData* d, NormalDraws& normal) {
    a_.setZero();
    for (int i = 0; i < w_std_.size(); ++i) a_[arm_dof_[i]] = w_std_[i] * normal();
    mj_mulM(mp_, d, Ma_.data(), a_.data());
    const Eigen::VectorXd& hd = drive_.implicit_damping;
    for (int v = 0; v < mp_->nv; ++v) d->qfrc_applied[v] = Ma_[v] + hd[v] * a_[v];
  }

 private:
  const mjModel* mp_;
  const internal::JointDrive& drive_;
  const std::vector<int>& arm_dof_;
  const std::vector<bool>& act_arm_;
  const ExecutionSettings& settings_;
  Eigen::VectorXd w_std_;       // (dof) process noise's acceleration std per physics step
  Eigen::VectorXd a_, f_, Ma_;  // (nv)
};

}  // namespace

// the obstacles' draw comes from a stream of its own, so that the arm's noise is the same with
// and without uncertain obstacles: translation position_std .* z (world) and yaw yaw_std * z
// about world z through the body's origin, as CollisionChecker::ObstacleShiftFor
ModelPtr Executor::Impl::ShiftedPhysics(ExecutionRun& run) const {
  ModelPtr shifted(mj_copyModel(nullptr, physics.get()), mj_deleteModel);
  if (!shifted) throw Error("Execute: mj_copyModel failed");
  NormalDraws normal(SplitMix64(run.seed ^ kGolden));
  const auto& obstacles = robot.uncertain_obstacles();
  for (size_t k = 0; k < obstacles.size(); ++k) {
    const UncertainObstacle& o = obstacles[k];
    Eigen::Vector3d dp;
    for (int i = 0; i < 3; ++i) dp[i] = o.position_std[i] * normal();
    const double yaw = o.yaw_std * normal();
    run.obstacle_draw.insert(run.obstacle_draw.end(), {dp[0], dp[1], dp[2], yaw});
    // in the parent's frame: p += R_WP^T dp, q = q_WP^-1 q_z q_WP q
    const Eigen::Quaterniond& q_WP = obstacle_parent[k];
    const Eigen::Quaterniond q_z(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
    mjtNum* pos = shifted->body_pos + 3 * o.body;
    mjtNum* quat = shifted->body_quat + 4 * o.body;
    Eigen::Map<Eigen::Vector3d>(pos) += q_WP.conjugate() * dp;
    const Eigen::Quaterniond q =
        (q_WP.conjugate() * q_z * q_WP * Eigen::Quaterniond(quat[0], quat[1], quat[2], quat[3]))
            .normalized();
    quat[0] = q.w();
    quat[1] = q.x();
    quat[2] = q.y();
    quat[3] = q.z();
  }
  return shifted;
}

ExecutionRun Executor::Impl::Run(int index, mjData* d) const {
  ExecutionRun run;
  run.index = index;
  run.seed = RunSeed(settings.seed, index);
  ModelPtr shifted(nullptr, mj_deleteModel);
  if (!robot.uncertain_obstacles().empty()) shifted = ShiftedPhysics(run);
  const mjModel* mp = shifted ? shifted.get() : physics.get();
  NormalDraws normal(run.seed);

  // initial state: home pose, the arm at q*_0 and qd*_0 plus noise
  ResetToHome(mp, d, robot.home_qpos());
  DrawInitialArmState(d, nominal, noise, arm_qpos, arm_dof, normal);

  LqgController controller(lqg, noise, dof);
  ArmDrive arm(mp, drive, arm_dof, act_arm, settings, noise, h);
  ContactMonitor contacts(
      {robot.model(), distance.get(), arm_geom, arm_index, reach, arm_qpos, other_qpos, settings});
  WarningTally warnings;
  const int site = robot.end_effector_site();
  Eigen::VectorXd q(dof), qd(dof), z(m);
  long stats_steps = 0;
  run.end_time = steps * h;
  for (int k = 0;; ++k) {
    // positions, velocities, inertia, bias and passive forces (and contacts, if simulated)
    mj_step1(mp, d);
    ++stats_steps;
    if (warnings.Collect(d)) {
      run.end_time = k * h;
      break;
    }
    const double time = k * h;
    const bool at_waypoint = k % n == 0;
    const int t = k / n;
    const int j = k / c;  // control step
    ReadArm(d, arm_qpos, arm_dof, q, qd);
    const Eigen::Map<const Eigen::Vector3d> p_WE(d->site_xpos + 3 * site);
    RecordTracking(q, q_ref.col(k), p_WE, p_ref.col(k), k % trace_every == 0, run);
    // collisions: continuous at every step, discrete at waypoints
    RecordContact(contacts.Check(d), time, at_waypoint ? t : -1, mp, run);
    if (at_waypoint) run.waypoint_deviation.push_back(Deviation(q, qd, nominal, t));
    if (k % c == 0) {  // control step: the kalman filter on the observation, then the feedback
      if (j >= 1) {
        Observe(d, site, p_star[j], R_star[j], q - q_ref.col(k), z);
        controller.Filter(j, z, normal);
      }
      if (at_waypoint) run.waypoint_estimate.push_back(controller.estimate());
      controller.Control(j);
    }
    if (k == steps || (run.collided && settings.stop_at_first_collision)) {
      run.end_time = time;
      break;
    }

    run.saturated_steps += arm.ComputedTorque(d, a_ref, k, controller.feedback());
    arm.ProcessNoise(d, normal);
    mj_step2(mp, d);
    if (warnings.Collect(d)) {
      run.end_time = (k + 1) * h;
      break;
    }
  }
  total_steps += stats_steps;
  total_exact += contacts.exact_checks();
  total_queries += contacts.distance_queries();
  run.warnings = warnings.Texts();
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
  if (index < 0) throw Error(fmt::format("Executor::RunOne: index {} must be >= 0", index));
  return impl_->Run(index, d);
}

const mjModel* Executor::physics_model() const { return impl_->physics.get(); }
double Executor::physics_timestep() const { return impl_->h; }
int Executor::steps_per_waypoint() const { return impl_->n; }
double Executor::trace_dt() const { return impl_->trace_every * impl_->h; }

ExecutionResult Executor::RunBatch(const ExecutionProgress& progress,
                                   const Context& context) const {
  const ExecutionSettings& s = impl_->settings;
  if (context.threads < 0) {
    throw Error(fmt::format("Execute: context.threads = {} must be >= 0", context.threads));
  }
  const auto start = std::chrono::steady_clock::now();
  const int threads = internal::ThreadCount(context.threads, s.runs);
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
      [&](DataPtr& d, long i) {
        context.stop.Check("Execute");
        out.runs[i] = impl_->Run(static_cast<int>(i), d.get());
      },
      report);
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
                        const ExecutionProgress& progress, const Context& context) {
  const Executor executor(robot, nominal, noise, lqg, settings);
  return executor.RunBatch(progress, context);
}

}  // namespace pchekov
