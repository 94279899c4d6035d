// TrajOpt-style trajectory optimization of the planning arm's waypoints, solved with Ipopt.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "pchekov/collision.h"
#include "pchekov/context.h"
#include "pchekov/path.h"

namespace pchekov {

// T = 20 by default: on the pole scene (20 sampled queries; roadmap, straight-line and re-solve
// seeds) T = 10 took about 0.45x the time of T = 20, but 1 of 20 straight-seed trajectories
// collided along the executed spline between its checked waypoints; T = 20 and T = 30 had none,
// and T = 30 took 1.7x as long (a benchmark since removed; `pchekov bench plan --waypoints T`
// measures the times).
struct TrajOptSettings {
  int waypoints = 20;              // T, including start and goal
  double safety_distance = 0.02;   // signed distance every waypoint keeps from obstacles (m)
  double velocity_fraction = 0.5;  // share of each joint's velocity limit the trajectory may use
  double min_dt = 0.05;            // smallest waypoint spacing (s)
  double joint_limit_margin = 0.05;  // interior waypoints keep this far inside the joint
                                     // limits (rad), unless the start or goal is closer: the
                                     // executed spline and the noise around it must not reach
                                     // the limit stops, which the linear models do not know
  double torque_fraction = 0.5;    // share of each motor's torque beyond holding the arm that
                                   // the nominal motion may use (TorqueFeasibleDt); the rest is
                                   // left to feedback and noise
  double penalty_weight = 1.0;     // weight of each penalized-configuration cost term
  double penalty_radius = 0.3;     // joint-space radius of a penalty term's influence (rad)
  double edge_resolution = 0.01;   // continuous-time check between waypoints (m), as CheckEdge
  int max_iterations = 30;         // outer iterations (SQP steps or convexification rounds)
  double time_limit = 5.0;         // wall-clock limit of one solve (s), like max_iterations a
                                   // limit of the algorithm; the caller's context may stop sooner
  double query_margin = 0.05;      // pairs closer than safety + hit-in + this are linearized (m)
  double trust_region = 0.3;       // SCO's initial box trust-region half-width (rad)
  double initial_penalty = 10.0;   // SCO's initial l1 weight on distance violations (1/m)
  double cost_tolerance = 1e-2;    // SCO stops when a step's predicted gain is below this share
                                   // of the cost
  bool whole_nlp = false;          // instead of SCO, one Ipopt NLP with exact distances per
                                   // round of constraint-set updates (slower; for comparison)
  bool ipopt_subproblems = false;  // SCO's convex subproblems in the built-in sparse
                                   // interior-point QP solver (src/qp_solver.h); true: in
                                   // Ipopt, as TrajOpt specifies (the same steps within
                                   // rounding, 30-40x slower)
};

// A configuration p-Chekov wants waypoint `waypoint` to move away from (Plist).
struct ConfigurationPenalty {
  int waypoint = 0;
  Eigen::VectorXd q;  // (dof) rad
};

// The data of one optimization: fixed start, joint-space goal, a seed path, and p-Chekov's
// per-waypoint hit-in distances (Dlist) and penalized configurations (Plist).
struct TrajOptProblem {
  Eigen::VectorXd start;       // (dof) rad, fixed
  Eigen::VectorXd goal;        // (dof) rad, fixed
  Path seed;                   // >= 2 configurations; see SolveTrajOpt
  std::vector<double> hit_in;  // (T) extra clearance per waypoint (m); empty = zeros
  std::vector<ConfigurationPenalty> penalties;
};

enum class TrajOptStatus {
  kSuccess,         // all constraints hold, including the edge checks between waypoints
  kInvalidInput,    // sizes or values of the problem are wrong (see message)
  kInfeasible,      // the optimizer converged to a point that violates a constraint
  kIterationLimit,  // max_iterations reached before the constraints held
  kTimeLimit,       // time_limit or the context's deadline reached
};
std::string ToString(TrajOptStatus status);

struct TrajOptResult {
  TrajOptStatus status = TrajOptStatus::kInvalidInput;
  std::string message;            // what failed, for a person
  Trajectory trajectory;          // T waypoints with dt, velocities and accelerations
  double cost = 0;                // objective at the solution
  std::vector<double> clearance;  // (T) minimum signed distance at each waypoint (m)
  int iterations = 0;
  int qp_iterations = 0;  // solver iterations summed over the subproblems (the whole-NLP rounds)
  double seconds = 0;
  // where the time went (s): distance linearizations, subproblems (their assembly
  // included), edge checks between waypoints; the rest is bookkeeping
  double distance_seconds = 0;
  double subproblem_seconds = 0;
  double edge_check_seconds = 0;
};

// Optimizes the waypoints: minimizes sum_t |q_{t+1} - q_t|^2 plus the penalty terms, subject to
// joint limits narrowed by joint_limit_margin (not past the start or goal), |q_{t+1} - q_t| <=
// velocity_fraction * vmax * dt per joint, and the signed distance >= safety_distance + hit_in[t]
// at each interior waypoint and at interpolated states between waypoints (near a fixed start or
// goal that is itself closer than that, the bound is capped at the end's clearance less 5 mm,
// growing by 5 mm per waypoint away from it), by sequential convex optimization (TrajOpt, Schulman
// et al. 2014): the distances are linearized with the collision checker's exact gradients, each
// convex subproblem (quadratic cost, linear constraints, l1 penalty on distance violations, box
// trust region) is solved with Ipopt, and the step is accepted by the ratio of true to predicted
// merit improvement.
//
// The initial waypoints are start, the seed and goal (seed ends equal to start or goal are not
// repeated): kept as they are when that makes T configurations (a previous solution keeps its
// waypoint numbering, to which hit_in and the penalties refer), else resampled to T by arc
// length; interior ones are clamped to that narrowed box. dt is chosen so that the arc-length
// resampled path uses at most 2/3 of the velocity limit and the initial waypoints at most all
// of it: dt = max(min_dt, 1.5 S(resampled), S(initial)) with S = max_{t,i} |dq_{t,i}| /
// (velocity_fraction vmax_i); the margin leaves the optimizer room to lengthen steps to bend
// the path; every later iterate keeps the velocity constraint. The returned trajectory's dt is
// then lengthened, if needed, to TorqueFeasibleDt(torque_fraction) so that the executor's
// motors can follow it (the waypoints, hence the path's shape and clearance, are unchanged). A
// penalty is the smooth bump
// penalty_weight * exp(-|q_w - p|^2 / (2 penalty_radius^2)); the subproblem takes its slope and
// its convex curvature, and on its flat top the slope at 0.1 radius, pointing away from p (or,
// at p, away from the nearest obstacle), so that penalizing a waypoint's current configuration
// (as p-Chekov does with a previous solution as the seed) moves it.
//
// kSuccess means every interior waypoint keeps its distance bound (within 1e-4 m) and every
// edge passes CheckEdge at edge_resolution; it is also returned when a limit is reached at an
// iterate that already holds them. Colliding start or goal: kInfeasible at once. Bad sizes or
// values: kInvalidInput naming the field (no exception). clearance holds each waypoint's
// minimum signed distance, capped at the query distance (safety + max hit-in + query_margin,
// at most the checker's max_query_distance). iterations counts subproblems (with whole_nlp:
// Ipopt iterations, limited to 10 * max_iterations).
//
// A cancelled context throws pchekov::Stopped (between iterations).
//
// Thread-safe: many solves may run at once on one checker. Ipopt 3.11 with MUMPS (dmumps_seq)
// is not reentrant (concurrent solves abort the process), so Ipopt calls (whole_nlp,
// ipopt_subproblems) are serialized by a process-wide mutex; the built-in subproblem solver,
// distance queries and edge checks run in parallel.
TrajOptResult SolveTrajOpt(const CollisionChecker& checker, const TrajOptProblem& problem,
                           const TrajOptSettings& settings = {}, const Context& context = {});

// Building blocks of SolveTrajOpt, declared for its tests; not part of the library's interface.
namespace internal {

// The objective at waypoints q (T x dof): sum_t |q_{t+1} - q_t|^2 plus, for each penalty at
// waypoint w with configuration p, penalty_weight * exp(-|q_w - p|^2 / (2 penalty_radius^2)).
double TrajOptCost(const Path& q, const std::vector<ConfigurationPenalty>& penalties,
                   const TrajOptSettings& settings);
// Its gradient with respect to all waypoints, waypoint-major ((T * dof) x 1).
Eigen::VectorXd TrajOptCostGradient(const Path& q,
                                    const std::vector<ConfigurationPenalty>& penalties,
                                    const TrajOptSettings& settings);

// The signed distance of one geom pair at the state q(s) = (1 - s) q_a + s q_{a+1} between
// waypoints a and a + 1, and its gradients with respect to both waypoints (the state's gradient
// split by the interpolation weights: (1 - s) g and s g). s = 0 is waypoint a itself.
struct StateDistance {
  int geom_arm = -1;
  int geom_other = -1;
  double distance = 0;         // (m)
  Eigen::VectorXd gradient_a;  // (dof) d distance / d q_a (m/rad)
  Eigen::VectorXd gradient_b;  // (dof) d distance / d q_{a+1} (m/rad); zero when s = 0
};
// Every pair closer than query_distance (m) at that state. Throws pchekov::Error unless
// 0 <= a < T, 0 <= s <= 1 and (when s > 0) a + 1 < T, or when the checker rejects the query
// distance.
std::vector<StateDistance> LinearizeState(const CollisionChecker& checker, const Path& q, int a,
                                          double s, double query_distance);

}  // namespace internal

}  // namespace pchekov
