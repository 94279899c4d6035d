// Collision risk of a trajectory under Gaussian state uncertainty: the probability that the
// collision indicator c(q) of the CollisionChecker is 1, per waypoint and per segment.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "pchekov/collision.h"
#include "pchekov/context.h"
#include "pchekov/lqg.h"
#include "pchekov/path.h"

namespace pchekov {

enum class RiskEstimator {
  kGaussHermite,     // tensor Gauss-Hermite quadrature, `nodes` per dimension (nodes^dof checks)
  kMonteCarlo,       // plain Monte Carlo, seeded
  kQuasiMonteCarlo,  // scrambled/shifted Sobol points through the inverse normal CDF
};
std::string ToString(RiskEstimator estimator);  // "gh", "mc", "qmc"
RiskEstimator RiskEstimatorFromString(const std::string& name);  // throws pchekov::Error

enum class RiskMode {
  kDiscrete,    // the paper: the chance constraint bounds the sum of waypoint risks
  kContinuous,  // the sum of segment risks (motion between waypoints included)
};
std::string ToString(RiskMode mode);  // "discrete", "continuous"
RiskMode RiskModeFromString(const std::string& name);  // throws pchekov::Error

// The defaults are p-Chekov's everywhere: quasi-Monte Carlo with 512 samples per waypoint, on
// the experiments as accurate as the paper's Gauss-Hermite n = 3 grid (2187 nodes for 7
// joints) for a quarter of the collision checks.
struct RiskSettings {
  RiskEstimator estimator = RiskEstimator::kQuasiMonteCarlo;
  int nodes = 3;              // Gauss-Hermite nodes per dimension, 1..20
  int samples = 512;          // MC/QMC collision checks per waypoint; 0 = nodes^dof
  std::uint64_t seed = 1;     // MC/QMC seed
  RiskMode mode = RiskMode::kContinuous;
  double edge_resolution = 0.01;  // segment risk: CheckEdge resolution (m)
  bool shortcut = true;       // clearance bounds: skip c(q) where they prove q free (exact),
                              // and advance along segments by clearance (see below)
};

// Points per waypoint that `settings` integrates over: nodes^dof for Gauss-Hermite; for MC/QMC
// `samples`, or nodes^dof when it is 0 (as many as the Gauss-Hermite grid).
long SamplePoints(const RiskSettings& settings, int dof);

// How far a distance query at a segment node state looks (m): a query costs more the farther
// it looks, and a node state needs only its nearby clearance.
inline constexpr double kNodeQueryDistance = 0.06;

// Risk of the arm at N(mean, covariance) (dof, dof x dof joint positions): the estimate of
// P(c(q) = 1), integrated in the Cholesky basis of the covariance. Throws pchekov::Error for
// wrong sizes, a covariance that is not symmetric positive semi-definite, or bad settings, and
// pchekov::Stopped when the context's termination is reached.
double WaypointRisk(const CollisionChecker& checker, const Eigen::VectorXd& mean,
                    const Eigen::MatrixXd& covariance, const RiskSettings& settings,
                    const Context& context = {});

struct TrajectoryRisk {
  std::vector<double> waypoint;  // (T) estimated collision probability at each waypoint
  std::vector<double> segment;   // (T - 1) of the motion from waypoint t to t + 1 (continuous
                                 // mode only; empty in discrete mode)
  double total = 0;              // sum of waypoint (discrete) or segment (continuous) risks
  long collision_checks = 0;     // c(q) evaluations made
  long skipped_checks = 0;       // waypoint nodes, and segment states a discretized edge check
                                 // would test, that clearance bounds proved free
  long distance_queries = 0;     // CollisionChecker::Clearance calls, both kinds:
  long center_queries = 0;       //   of them at clearance centres (waypoint means and nominal
                                 //   states), looking up to max_query_distance; the others at
                                 //   segment node states, looking kNodeQueryDistance
  double seconds = 0;
  double query_seconds = 0;  // of it inside those checks and queries, summed over threads
};

// Risks of every waypoint (and segment) of `trajectory`, with position covariances
// `covariances` (T, each dof x dof). Parallel over waypoints and nodes on the context's threads;
// the result does not depend on the thread count. Throws as WaypointRisk. Every waypoint uses the same standard normal points y (nodes or
// samples), mapped through the unpivoted (semi-definite) Cholesky factor L_t, which is
// continuous in the covariance. Segment t -> t + 1 (continuous mode) collides for point y when
// any state of the polyline n(s) + (1 - s) L_t y + s L_{t+1} y collides, with n(s) the nominal
// cubic spline split into the fewest straight pieces within edge_resolution / 2 of it (sweep
// bound): the comonotone coupling of consecutive deviations, an approximation of their strong
// LQG-MP correlation. With settings.shortcut each polyline is walked by conservative
// advancement (a state whose clearance is d proves free every state within d of it in the
// sweep bound; below the edge resolution of clearance, states are checked at that spacing);
// without it each piece is checked at CheckEdge's states (the reference). Both ends count, so
// segment[t] >= max(waypoint[t], waypoint[t + 1]). Continuous mode needs qd and dt > 0; with
// T = 1 there is no segment and total is the waypoint risk.
//
// With uncertain obstacles (Robot::uncertain_obstacles) each MC/QMC point also draws their pose
// (obstacle_inputs() more standard normals, after the joints'), kept at the waypoint and along
// the segment polyline of that point; the Gauss-Hermite estimator refuses them.
TrajectoryRisk EstimateTrajectoryRisk(const CollisionChecker& checker,
                                      const Trajectory& trajectory,
                                      const std::vector<Eigen::MatrixXd>& covariances,
                                      const RiskSettings& settings,
                                      const Context& context = {});

// The whole motion's collision probability: P(the arm collides at any time along it).
struct MotionRiskSettings {
  RiskEstimator estimator = RiskEstimator::kQuasiMonteCarlo;  // kMonteCarlo or kQuasiMonteCarlo
  int samples = 1024;             // deviation trajectories, over all replicates
  int replicates = 16;            // QMC: independent random shifts of samples / replicates points
  double confidence = 0.95;       // two-sided level of the interval
  std::uint64_t seed = 1;         // of the draws or the shifts
  double edge_resolution = 0.01;  // between waypoints, as RiskSettings::edge_resolution (m)
  bool shortcut = true;           // as RiskSettings::shortcut
};

struct MotionRisk {
  double estimate = 0;  // fraction of the sampled motions that collide
  double lower = 0;     // its interval at settings.confidence
  double upper = 0;
  double confidence = 0;  // the interval's level
  int samples = 0;
  int collisions = 0;         // sampled motions that collide
  long collision_checks = 0;  // c(q) evaluations made
  long distance_queries = 0;  // CollisionChecker::Clearance calls
  double seconds = 0;
  double query_seconds = 0;  // of it inside those checks and queries, summed over threads
};

// P(collision anywhere along `trajectory`) executed under `lqg` (ComputeLqgMp on it): each
// sample is a whole deviation trajectory drawn by lqg.SampleDeviations (Monte Carlo: seeded
// independent draws; QMC: `replicates` randomly shifted Sobol sets, at most the first 1000
// inputs quasi-random and the rest random), added to the nominal spline with the deviation
// between control steps of lqg.DeviationAt, and checked at every waypoint and continuously
// between them (the fewest straight pieces per control step within edge_resolution / 2 of the
// curve, walked as EstimateTrajectoryRisk's segments are). Interval: Monte Carlo,
// Clopper-Pearson on the count; QMC, Student's t on the replicate means, or Clopper-Pearson on
// the pooled count when the replicates all agree (e.g. all 0). It covers the sampling error
// only, not the linearized model's. Parallel over samples on the context's threads; the result
// does not depend on the thread count. Throws pchekov::Error for an lqg of another trajectory
// (sizes, dt), estimator kGaussHermite, samples too few for the interval asked (at least
// log(tail) / log(1/2) so that no collisions bound the risk below 1/2, and for QMC a multiple
// of replicates >= 2), a confidence outside (0, 1) or a bad edge_resolution; pchekov::Stopped
// when the context's termination is reached.
// With uncertain obstacles each motion also draws their pose (the first obstacle_inputs() of its
// inputs), kept along the whole motion.
MotionRisk EstimateMotionRisk(const CollisionChecker& checker, const Trajectory& trajectory,
                              const LqgResult& lqg, const MotionRiskSettings& settings = {},
                              const Context& context = {});

// Throws pchekov::Error naming `caller` for the settings EstimateMotionRisk refuses, for
// callers that refuse them before expensive work.
void ValidateMotionRiskSettings(const MotionRiskSettings& settings, const std::string& caller);

}  // namespace pchekov
