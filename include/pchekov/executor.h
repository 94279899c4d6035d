// The executor: noisy executions of a nominal trajectory in MuJoCo's full dynamics, driven by
// computed torque plus LQR feedback on a Kalman filter's estimate, with collisions counted in
// continuous time (every physics step) and discrete time (at waypoints). This is the ground
// truth that the planner's risk estimates are measured against.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "pchekov/lqg.h"
#include "pchekov/context.h"
#include "pchekov/path.h"
#include "pchekov/robot.h"

namespace pchekov {

struct ExecutionSettings {
  int runs = 100;                        // noisy executions in the batch (>= 1)
  std::uint64_t seed = 1;                // batch seed; run i draws from RunSeed(seed, i)
  bool stop_at_first_collision = false;  // end a run at its first contact (else run to the end)
  double trace_dt = 0;                   // end-effector trace spacing (s); 0 = dT / 4
  bool contact_forces = false;           // contacts push the arm (else detected, not simulated)
  bool skip_free_steps = true;           // skip contact checks that a distance bound rules out
  double skip_distance = 0.1;            // query distance of that bound (m), > 0
  double hold_stiffness = 400;           // PD law holding the other joints at home (1/s^2)
  double hold_damping = 40;              // (1/s)
};

// One noisy execution of a plan in full dynamics.
struct ExecutionRun {
  int index = 0;                      // run number in the batch
  std::uint64_t seed = 0;             // this run's own seed (derived from the batch seed)
  bool collided = false;              // continuous time: a contact at any physics step
  double first_collision_time = -1;   // (s) first contact, -1 when none
  std::vector<std::string> first_collision_geoms;  // the two geoms of the first contact
  bool collided_discrete = false;     // a contact at a waypoint time
  int first_collision_waypoint = -1;  // first waypoint in contact, -1 when none
  std::vector<int> colliding_waypoints;  // every waypoint in contact (discrete time)
  double max_position_error = 0;      // max over time of |q - q*| (rad, Euclidean, arm joints)
  double max_end_effector_error = 0;  // max over time of the site's position error (m)
  std::vector<std::string> warnings;  // MuJoCo warnings raised during the run (instability...)
  int saturated_steps = 0;            // physics steps where a planning-arm motor hit its limit
  double end_time = 0;                // (s) when the run ended: the duration unless it stopped
  std::vector<Eigen::Vector3d> end_effector_trace;  // site position every trace_dt (m, world)
  // (T; fewer when the run stopped early) true [q - q*; qd - qd*] at waypoints (2 dof)
  std::vector<Eigen::VectorXd> waypoint_deviation;
  std::vector<Eigen::VectorXd> waypoint_estimate;   // (same) the Kalman filter's xh_t (2 dof)
  // (4 per Robot::uncertain_obstacles()) the run's obstacle pose: dx dy dz (m, world), yaw (rad)
  std::vector<double> obstacle_draw;
};

// A batch of executions of one nominal trajectory.
struct ExecutionResult {
  double physics_timestep = 0;  // (s)
  double trace_dt = 0;          // spacing of end_effector_trace samples (s)
  double dt = 0;                // waypoint spacing dT of the trajectory (s)
  double seconds = 0;           // wall-clock time of the batch
  std::vector<ExecutionRun> runs;

  int continuous_collisions() const;  // runs that collided in continuous time
  int discrete_collisions() const;    // runs that collided at a waypoint
};

// Called on the thread that called Execute() after each finished run (in completion order).
using ExecutionProgress = std::function<void(int done, int total)>;

// The seed of run `index` of a batch: the index-th output of a SplitMix64 stream started at
// `batch_seed`, so that every run has its own std::mt19937_64 stream whatever thread runs it.
std::uint64_t RunSeed(std::uint64_t batch_seed, int index);

// Executes a nominal trajectory of `robot`'s arm under `noise`, with the controller and filter
// of `lqg` (LQG-MP along the same trajectory, usually ComputeLqgMp(robot, nominal, noise)).
//
// Simulation. A copy of the robot's model is stepped with mj_step1 / mj_step2 at a physics
// timestep h <= the model's timestep that divides the control step dc = dT / lqg.substeps
// (h = dc / ceil(dc / timestep)). At every
// step the arm's desired acceleration is a_ref + u with a_ref the second difference of the
// spline reference Sample(nominal, t) at the step times (so that without noise the simulated
// positions equal the spline at every step, and the velocity, a backward difference, lags qd*
// by h/2 qdd* + O(h^2)) and u = L_j xh_j held from control step j to j + 1; the
// other joints (the second arm, the head) get a PD law toward their home pose. Computed torque
// tau = (M(q) + h D) a + c(q, qd) - passive(q, qd), the same as mj_inverse's qfrc_inverse without
// contacts plus the term h D a that Euler's implicit joint damping D takes back, is applied
// through the joint motors (ctrl = tau / gear, clamped to ctrlrange; the steps where a planning
// joint saturates are counted); joints without a motor get no torque. The arm joints must each
// have one joint motor.
//
// Noise, drawn from the run's own stream: initial state q*_0 + N(0, initial_position_std^2),
// qd*_0 + N(0, initial_velocity_std^2); at every step the generalized force (M + h D) w with
// w ~ N(0, acceleration_psd / h) per arm joint, so the realized acceleration noise is w and
// one control step adds the covariance LqgResult::M assumes (up to the O(h / dc) error of
// semi-implicit Euler); at each control step j >= 1 the observation of the true simulated
// state: site position and world-frame rotation vector of R R*_j^T (R*_j at the reference's
// q*_j), with N(0, camera_*_std^2) noise, then joint positions with N(0, encoder_std^2) noise
// when lqg has 6 + dof observation rows. The Kalman filter (xh_0 = 0, xh- = A xh + B u,
// xh = xh- + K_j (zb - H_j xh-)) sees only those observations. Each run records its deviation
// from [q*_t; qd*_t] and the filter's estimate at the waypoints. Zero noise values are allowed
// (the noise model need not be valid for LQG-MP: the filter's gains come from `lqg`).
//
// Uncertain obstacles (Robot::uncertain_obstacles): each run draws one pose of them from a stream
// of its own (derived from its seed, so the arm's noise is the same as without them), moves
// their bodies in a per-run copy of the physics model, and keeps them there for the run.
//
// Collisions: a run collides (continuous time) when, at any physics step, the model's contacts
// at margin 0 include one with a planning-arm geom; discrete time checks the waypoint times
// only. With contact_forces false (the default) the physics model has contacts disabled: the
// arm passes through what it touches and keeps following its controller, so the discrete counts
// measure the controlled states alone; contacts are still detected at every step by
// mj_collision on the true state. skip_free_steps skips the check at steps that cannot be in
// contact: after a signed-distance query (margin skip_distance) finds arm geom g at least d_g
// from everything, g cannot touch anything until the arm joints have moved so far that
// sum_i reach_{g,i} |dq_i| >= d_g (reach_{g,i}: a bound on g's distance from joint i's axis;
// for two arm geoms, the sum of both bounds); a check within 1 mm of contact is decided by the
// margin-0 collision pass. Results are the same as without skipping. By default a run continues
// to the end after a collision, so the discrete counts are complete; stop_at_first_collision
// ends it at the first contact.
//
// A run also ends early when MuJoCo flags the state as bad (non-finite qpos, qvel or qacc):
// its warnings list says so. Results depend only on the inputs and settings.seed, not on the
// thread count (the context's). Throws pchekov::Error for runs < 1, threads < 0, an lqg that does not match
// the trajectory (size, control steps, dt, dimensions), a nominal trajectory with fewer than 2
// waypoints or the wrong joint count, a noise model of the wrong size or with negative values,
// and a model whose arm joints lack motors; pchekov::Stopped when the context's termination is
// reached (tested before each run).
ExecutionResult Execute(const Robot& robot, const Trajectory& nominal, const NoiseModel& noise,
                        const LqgResult& lqg, const ExecutionSettings& settings = {},
                        const ExecutionProgress& progress = nullptr,
                        const Context& context = {});

// The same, one run at a time: precomputes the reference once, then RunOne() executes run
// `index` (seed RunSeed(settings.seed, index)) on a caller-owned mjData made by MakeData().
// Thread-safe for distinct mjData. Copies its arguments except the robot, which must outlive it.
class Executor {
 public:
  Executor(const Robot& robot, const Trajectory& nominal, const NoiseModel& noise,
           const LqgResult& lqg, const ExecutionSettings& settings = {});
  ~Executor();
  Executor(const Executor&) = delete;
  Executor& operator=(const Executor&) = delete;

  // An mjData for the physics model (all joints at home).
  DataPtr MakeData() const;
  ExecutionRun RunOne(int index, mjData* d) const;
  // All settings.runs runs on the context's threads.
  ExecutionResult RunBatch(const ExecutionProgress& progress = nullptr,
                           const Context& context = {}) const;

  const mjModel* physics_model() const;  // the model stepped (contacts off unless contact_forces)
  double physics_timestep() const;       // h (s)
  int steps_per_waypoint() const;        // dT / h
  double trace_dt() const;               // the trace spacing used (s), a multiple of h

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pchekov
