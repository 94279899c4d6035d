#include "pchekov/trajopt.h"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "ipopt_solver.h"
#include "pchekov/error.h"
#include "pchekov/time_scaling.h"
#include "qp_solver.h"
#include "timing.h"

namespace pchekov {

std::string ToString(TrajOptStatus status) {
  switch (status) {
    case TrajOptStatus::kSuccess:
      return "success";
    case TrajOptStatus::kInvalidInput:
      return "invalid input";
    case TrajOptStatus::kInfeasible:
      return "infeasible";
    case TrajOptStatus::kIterationLimit:
      return "iteration limit";
    case TrajOptStatus::kTimeLimit:
      return "time limit";
  }
  return "unknown";
}

namespace internal {

namespace {

// gradient of one penalty bump at q_w (dof)
Eigen::VectorXd PenaltyGradient(const Eigen::VectorXd& q_w, const Eigen::VectorXd& p,
                                const TrajOptSettings& settings) {
  const double r2 = settings.penalty_radius * settings.penalty_radius;
  const Eigen::VectorXd u = q_w - p;
  return -settings.penalty_weight * std::exp(-u.squaredNorm() / (2 * r2)) / r2 * u;
}

}  // namespace

double TrajOptCost(const Path& q, const std::vector<ConfigurationPenalty>& penalties,
                   const TrajOptSettings& settings) {
  double cost = 0;
  for (size_t t = 0; t + 1 < q.size(); ++t) cost += (q[t + 1] - q[t]).squaredNorm();
  const double r2 = settings.penalty_radius * settings.penalty_radius;
  for (const auto& p : penalties) {
    cost += settings.penalty_weight * std::exp(-(q[p.waypoint] - p.q).squaredNorm() / (2 * r2));
  }
  return cost;
}

Eigen::VectorXd TrajOptCostGradient(const Path& q,
                                    const std::vector<ConfigurationPenalty>& penalties,
                                    const TrajOptSettings& settings) {
  const int T = static_cast<int>(q.size());
  const int dof = T > 0 ? static_cast<int>(q[0].size()) : 0;
  Eigen::VectorXd g = Eigen::VectorXd::Zero(T * dof);
  for (int t = 0; t + 1 < T; ++t) {
    const Eigen::VectorXd d = 2 * (q[t + 1] - q[t]);
    g.segment(t * dof, dof) -= d;
    g.segment((t + 1) * dof, dof) += d;
  }
  for (const auto& p : penalties) {
    g.segment(p.waypoint * dof, dof) += PenaltyGradient(q[p.waypoint], p.q, settings);
  }
  return g;
}

std::vector<StateDistance> LinearizeState(const CollisionChecker& checker, const Path& q, int a,
                                          double s, double query_distance) {
  const int T = static_cast<int>(q.size());
  if (a < 0 || a >= T || (s > 0 && a + 1 >= T) || !(s >= 0 && s <= 1)) {
    throw Error(fmt::format(
        "LinearizeState: state (a = {}, s = {:g}) is outside a trajectory of {} waypoints", a, s,
        T));
  }
  const Eigen::VectorXd state = s > 0 ? Eigen::VectorXd((1 - s) * q[a] + s * q[a + 1]) : q[a];
  const auto proximities = checker.Proximities(state, query_distance);
  std::vector<StateDistance> out;
  out.reserve(proximities.size());
  for (const auto& p : proximities) {
    StateDistance d;
    d.geom_arm = p.geom_arm;
    d.geom_other = p.geom_other;
    d.distance = p.distance;
    d.gradient_a = (1 - s) * p.gradient;
    d.gradient_b = s * p.gradient;
    out.push_back(std::move(d));
  }
  return out;
}

}  // namespace internal

namespace {

using internal::StateDistance;

// sco constants; trajopt's defaults (Schulman et al. 2014) where marked
constexpr double kImproveRatio = 0.25;      // trajopt: accept a step above this ratio
constexpr double kTrustShrink = 0.5;        // trajopt: 0.1; 0.5 and 2 measured 25% fewer
constexpr double kTrustExpand = 2.0;        // ipopt iterations on the pole scene (trajopt: 1.5)
constexpr double kMinTrust = 1e-4;          // trajopt: converged below this box (rad)
constexpr double kMaxTrust = 1.0;           // largest box (rad)
constexpr double kMinApproxImprove = 1e-5;  // converged below this model improvement
constexpr double kPenaltyIncrease = 10;     // trajopt merit_coeff_increase_ratio
constexpr int kMaxPenaltyIncreases = 4;     // up to 1e4 x the initial penalty
constexpr double kFeasibilityTol = 1e-4;    // a distance may fall this far below its bound (m)
constexpr double kTargetMargin = 2e-4;      // the subproblem aims this far above each bound (m)
constexpr double kEndSlack = 5e-3;  // states next to a fixed end may be this much closer (m)
constexpr double kEndRamp = 5e-3;   // from there the bound grows by this per waypoint (m)
constexpr int kMaxStatesPerEdge = 6;        // interpolated states per edge, incl. the midpoint

// The box interior waypoints keep to: the joint limits narrowed by `margin`, but never past the
// fixed start or goal, which may lie closer to a limit.
struct JointBox {
  Eigen::VectorXd lower, upper;
};
JointBox InteriorBox(const Robot& robot, const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                     double margin) {
  return {(robot.lower_limits().array() + margin).matrix().cwiseMin(start).cwiseMin(goal),
          (robot.upper_limits().array() - margin).matrix().cwiseMax(start).cwiseMax(goal)};
}

// a state between waypoints a and a + 1: q = (1 - s) q_a + s q_{a+1}; s = 0 is waypoint a
struct State {
  int a = 0;
  double s = 0;
};

// the true distances and merit terms of one trajectory
struct Evaluation {
  double cost = 0;                                // path length surrogate + penalties
  double violation = 0;                           // sum over states and pairs of hinges (m)
  std::vector<std::vector<StateDistance>> pairs;  // per state
  std::vector<double> min_distance;               // per state, capped at the query (m)
  bool waypoints_ok = true;                       // every waypoint state within tolerance
};

struct EdgeFailure {
  int edge = 0;
  double s = 0;
};

class WholeNlp;

class Solver {
 public:
  Solver(const CollisionChecker& checker, const TrajOptProblem& problem,
         const TrajOptSettings& settings, Path q, JointBox box, double dt,
         std::vector<double> hit, double query, Clock::time_point start_time,
         const Termination& stop, double time_limit)
      : checker_(checker),
        robot_(checker.robot()),
        settings_(settings),
        penalties_(problem.penalties),
        T_(static_cast<int>(q.size())),
        dof_(robot_.dof()),
        dt_(dt),
        hit_(std::move(hit)),
        query_(query),
        start_time_(start_time),
        stop_(stop),
        time_limit_(time_limit),
        q_(std::move(q)),
        box_(std::move(box)) {
    vlim_ = settings.velocity_fraction * robot_.velocity_limits() * dt_;
    // a fixed end closer to an obstacle than the safety distance caps the bounds near it: the
    // cap starts kEndSlack below the end's own clearance and grows by kEndRamp per waypoint
    start_cap_ = checker_.MinDistance(q_.front(), query_) - kEndSlack;
    goal_cap_ = checker_.MinDistance(q_.back(), query_) - kEndSlack;
    for (int a = 1; a + 1 < T_; ++a) states_.push_back({a, 0.0});
    for (int a = 0; a + 1 < T_; ++a) states_.push_back({a, 0.5});
    mu_ = settings.initial_penalty;
    trust_ = settings.trust_region;
  }

  // sequential convex optimization (the default)
  TrajOptResult RunSco();
  // the whole problem as one nlp per round of constraint-set updates (settings.whole_nlp)
  TrajOptResult RunNlp();

 private:
  friend class WholeNlp;
  double Bound(const State& st) const {
    double bound = settings_.safety_distance + (1 - st.s) * hit_[st.a] +
                   (st.s > 0 ? st.s * hit_[st.a + 1] : 0.0);
    const double u = st.a + st.s;  // position in waypoint steps from the start
    bound = std::min(bound, std::max(0.0, start_cap_ + kEndRamp * u));
    bound = std::min(bound, std::max(0.0, goal_cap_ + kEndRamp * (T_ - 1 - u)));
    return bound;
  }
  double Merit(const Evaluation& e) const { return e.cost + mu_ * e.violation; }
  double Seconds() const {
    return Since(start_time_);
  }
  // the solve's own limit or the caller's termination; a cancellation throws
  bool OutOfTime() const {
    if (stop_.cancelled()) throw Stopped("SolveTrajOpt: cancelled");
    return stop_.Reached();
  }
  int Variables() const { return (T_ - 2) * dof_; }
  // column of waypoint t's joint i, or -1 for the fixed start and goal
  int Column(int t, int i) const { return t >= 1 && t <= T_ - 2 ? (t - 1) * dof_ + i : -1; }

  // the penalties' quadratic model about the current iterate
  struct PenaltyModel {
    Eigen::VectorXd gradient;                // (variables)
    std::vector<Eigen::MatrixXd> curvature;  // (dof x dof) per waypoint, empty = zero
  };

  Evaluation Evaluate(const Path& q) const;
  // the convex subproblem about q_ at trust region trust_: its step and model merit
  bool SolveSubproblem(const Evaluation& e, Path* q_new, double* model_merit, int* qp_iterations);
  int CountSlacks(const Evaluation& e) const;
  PenaltyModel ModelPenalties(const Evaluation& e) const;
  Eigen::VectorXd AwayFromPenalty(const Evaluation& e, int w, const Eigen::VectorXd& u) const;
  void StartQp(int nq, int slacks, ipopt::QuadraticProgram* qp) const;
  void AddPathLengthAndCurvature(const PenaltyModel& penalty, ipopt::QuadraticProgram* qp) const;
  Eigen::VectorXd BoundWaypoints(ipopt::QuadraticProgram* qp) const;
  void AddRows(const Evaluation& e, const Eigen::VectorXd& x0, int slacks,
               ipopt::QuadraticProgram* qp) const;
  double AddDistanceGradient(const State& st, const StateDistance& p, const Eigen::VectorXd& x0,
                             int row, ipopt::QuadraticProgram* qp) const;
  double ModelMerit(const Evaluation& e, const PenaltyModel& penalty, const Path& q_new,
                    const Eigen::VectorXd& x, const Eigen::VectorXd& x0) const;
  std::vector<EdgeFailure> CheckEdges(const Path& q) const;
  bool AddStates(const std::vector<EdgeFailure>& failures);
  TrajOptResult Finish(TrajOptStatus status, const std::string& message, const Evaluation& e) const;
  std::string ViolationMessage(const Evaluation& e) const;
  Path ToPath(const double* x) const;

  const CollisionChecker& checker_;
  const Robot& robot_;
  const TrajOptSettings& settings_;
  const std::vector<ConfigurationPenalty>& penalties_;
  const int T_, dof_;
  const double dt_;
  const std::vector<double> hit_;
  const double query_;
  const Clock::time_point start_time_;
  const Termination stop_;  // the caller's termination within settings.time_limit
  const double time_limit_;  // (s) the sooner of the two when the solve began
  double start_cap_ = 0, goal_cap_ = 0;  // bounds near the fixed ends (m), see the constructor
  Eigen::VectorXd vlim_;  // (dof) largest change per step (rad)
  std::vector<State> states_;
  Path q_;
  const JointBox box_;  // interior waypoints' joint bounds
  double mu_ = 0, trust_ = 0;
  int iterations_ = 0;
  int qp_iterations_ = 0;  // solver iterations over all subproblems
  // time spent per stage (s), for TrajOptResult
  mutable double distance_seconds_ = 0, subproblem_seconds_ = 0, edge_check_seconds_ = 0;
};

Evaluation Solver::Evaluate(const Path& q) const {
  StageTimer timer(distance_seconds_);
  Evaluation e;
  e.cost = internal::TrajOptCost(q, penalties_, settings_);
  e.pairs.resize(states_.size());
  e.min_distance.assign(states_.size(), query_);
  for (size_t k = 0; k < states_.size(); ++k) {
    const State& st = states_[k];
    e.pairs[k] = internal::LinearizeState(checker_, q, st.a, st.s, query_);
    const double bound = Bound(st);
    for (const auto& p : e.pairs[k]) {
      e.violation += std::max(0.0, bound + kTargetMargin - p.distance);
      e.min_distance[k] = std::min(e.min_distance[k], p.distance);
    }
    if (st.s == 0 && e.min_distance[k] < bound - kFeasibilityTol) e.waypoints_ok = false;
  }
  return e;
}

bool Solver::SolveSubproblem(const Evaluation& e, Path* q_new, double* model_merit,
                             int* qp_iterations) {
  StageTimer timer(subproblem_seconds_);
  const int nq = Variables();
  const int slacks = CountSlacks(e);
  const PenaltyModel penalty = ModelPenalties(e);
  ipopt::QuadraticProgram qp;
  StartQp(nq, slacks, &qp);
  qp.c.head(nq) += penalty.gradient;
  AddPathLengthAndCurvature(penalty, &qp);
  const Eigen::VectorXd x0 = BoundWaypoints(&qp);
  AddRows(e, x0, slacks, &qp);

  // the step only needs to be good, not exact: the model merit is recomputed from x below
  const ipopt::Result r =
      settings_.ipopt_subproblems ? ipopt::Solve(qp, ipopt::StepOptions()) : qp::Solve(qp);
  *qp_iterations = r.iterations;
  qp_iterations_ += r.iterations;
  if (!r.solved) {
    spdlog::debug("trajopt: subproblem failed ({}, {} iterations)", r.message, r.iterations);
    return false;
  }

  // the new waypoints (bounds restored exactly) and the model merit there
  Eigen::VectorXd x = r.x.head(nq).cwiseMax(qp.x_lower.head(nq)).cwiseMin(qp.x_upper.head(nq));
  *q_new = q_;
  for (int t = 1; t <= T_ - 2; ++t) (*q_new)[t] = x.segment(Column(t, 0), dof_);
  *model_merit = ModelMerit(e, penalty, *q_new, x, x0);
  return true;
}

// one slack per linearized distance below its target at the current iterate
int Solver::CountSlacks(const Evaluation& e) const {
  int slacks = 0;
  for (size_t k = 0; k < states_.size(); ++k) {
    const double target = Bound(states_[k]) + kTargetMargin;
    for (const auto& p : e.pairs[k]) slacks += p.distance < target;
  }
  return slacks;
}

// Penalties: the bump's slope, and its curvature where that is convex (along q_w - p beyond one
// radius: f (|u|^2 / r^2 - 1) / r^2); at the bump's peak the slope vanishes, so below 0.1 radius
// it is taken at 0.1 radius, pointing away from p (or, at p itself, away from the nearest
// obstacle), so that a penalty on the current configuration still pushes it away.
Solver::PenaltyModel Solver::ModelPenalties(const Evaluation& e) const {
  PenaltyModel model;
  model.gradient = Eigen::VectorXd::Zero(Variables());
  model.curvature.resize(T_);
  const double r2 = settings_.penalty_radius * settings_.penalty_radius;
  for (const auto& p : penalties_) {
    if (Column(p.waypoint, 0) < 0) continue;
    Eigen::VectorXd u = q_[p.waypoint] - p.q;
    if (u.squaredNorm() > r2) {
      const double f = settings_.penalty_weight * std::exp(-u.squaredNorm() / (2 * r2));
      const Eigen::VectorXd n = u.normalized();
      Eigen::MatrixXd& curvature = model.curvature[p.waypoint];
      if (curvature.size() == 0) curvature = Eigen::MatrixXd::Zero(dof_, dof_);
      curvature += f * (u.squaredNorm() / r2 - 1) / r2 * n * n.transpose();
    }
    const double floor = 0.1 * settings_.penalty_radius;
    if (u.norm() < floor) u = floor * AwayFromPenalty(e, p.waypoint, u).normalized();
    model.gradient.segment(Column(p.waypoint, 0), dof_) +=
        internal::PenaltyGradient(p.q + u, p.q, settings_);
  }
  return model;
}

// the direction a penalty at waypoint w pushes in when its configuration is u from the bump's
// centre: u itself, or at the centre away from the nearest obstacle (else along joint 0)
Eigen::VectorXd Solver::AwayFromPenalty(const Evaluation& e, int w,
                                        const Eigen::VectorXd& u) const {
  if (u.norm() >= 1e-9 * settings_.penalty_radius) return u;
  Eigen::VectorXd dir = Eigen::VectorXd::Unit(dof_, 0);
  for (size_t k = 0; k < states_.size(); ++k) {
    if (states_[k].a == w && states_[k].s == 0 && !e.pairs[k].empty() &&
        e.pairs[k].front().gradient_a.norm() > 0) {
      dir = e.pairs[k].front().gradient_a;
    }
  }
  return dir;
}

// n = nq waypoint variables and the slacks, which cost mu each and are >= 0
void Solver::StartQp(int nq, int slacks, ipopt::QuadraticProgram* qp) const {
  const int n = nq + slacks;
  qp->c = Eigen::VectorXd::Zero(n);
  qp->x_lower.resize(n);
  qp->x_upper.resize(n);
  qp->x_start.resize(n);
  qp->c.tail(slacks).setConstant(mu_);
  qp->x_lower.tail(slacks).setZero();
  qp->x_upper.tail(slacks).setConstant(std::numeric_limits<double>::infinity());
}

// hessian: the path-length surrogate (2 |q_t|^2 per interior waypoint, -2 q_t . q_{t+1} per
// interior pair) plus the penalty curvature about the current iterate, with their linear terms
void Solver::AddPathLengthAndCurvature(const PenaltyModel& penalty,
                                       ipopt::QuadraticProgram* qp) const {
  const std::vector<Eigen::MatrixXd>& curvature = penalty.curvature;
  for (int t = 1; t <= T_ - 2; ++t) {
    for (int i = 0; i < dof_; ++i) {
      for (int j = 0; j <= i; ++j) {
        const double h = (i == j ? 4.0 : 0.0) + (curvature[t].size() ? curvature[t](i, j) : 0.0);
        if (i == j || h != 0) qp->AddHessian(Column(t, i), Column(t, j), h);
      }
      if (t + 1 <= T_ - 2) qp->AddHessian(Column(t + 1, i), Column(t, i), -2.0);
    }
    if (curvature[t].size()) qp->c.segment(Column(t, 0), dof_) -= curvature[t] * q_[t];
  }
  qp->c.segment(Column(1, 0), dof_) -= 2 * q_[0];
  qp->c.segment(Column(T_ - 2, 0), dof_) -= 2 * q_[T_ - 1];
}

// bounds: joint limits, trust region, and the velocity limit to the fixed start and goal;
// returns the current iterate x0, the start
Eigen::VectorXd Solver::BoundWaypoints(ipopt::QuadraticProgram* qp) const {
  const int nq = Variables();
  Eigen::VectorXd x0(nq);
  for (int t = 1; t <= T_ - 2; ++t) x0.segment(Column(t, 0), dof_) = q_[t];
  for (int t = 1; t <= T_ - 2; ++t) {
    Eigen::VectorXd lo = box_.lower.cwiseMax((q_[t].array() - trust_).matrix());
    Eigen::VectorXd hi = box_.upper.cwiseMin((q_[t].array() + trust_).matrix());
    if (t == 1) {
      lo = lo.cwiseMax(q_[0] - vlim_);
      hi = hi.cwiseMin(q_[0] + vlim_);
    }
    if (t == T_ - 2) {
      lo = lo.cwiseMax(q_[T_ - 1] - vlim_);
      hi = hi.cwiseMin(q_[T_ - 1] + vlim_);
    }
    // the current iterate is feasible; guard against round-off
    lo = lo.cwiseMin(q_[t]);
    hi = hi.cwiseMax(q_[t]);
    qp->x_lower.segment(Column(t, 0), dof_) = lo;
    qp->x_upper.segment(Column(t, 0), dof_) = hi;
  }
  qp->x_start.head(nq) = x0;
  return x0;
}

// Rows: linearized distances, then velocity limits between interior waypoints. A row the
// current iterate violates gets a slack with the l1 penalty mu (so the subproblem is always
// feasible), a satisfied row stays a hard linear constraint (the iterate satisfies it).
void Solver::AddRows(const Evaluation& e, const Eigen::VectorXd& x0, int slacks,
                     ipopt::QuadraticProgram* qp) const {
  const int nq = Variables();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> slack_start, g_lo, g_hi;
  int row = 0;
  for (size_t k = 0; k < states_.size(); ++k) {
    const State& st = states_[k];
    const double target = Bound(st) + kTargetMargin;
    for (const auto& p : e.pairs[k]) {
      const double lhs0 = AddDistanceGradient(st, p, x0, row, qp);
      if (p.distance < target) {
        const int slack = static_cast<int>(slack_start.size());
        qp->AddJacobian(row, nq + slack, 1.0);
        slack_start.push_back(target - p.distance);
      }
      g_lo.push_back(target - p.distance + lhs0);
      g_hi.push_back(inf);
      ++row;
    }
  }
  for (int t = 1; t + 1 <= T_ - 2; ++t) {
    for (int i = 0; i < dof_; ++i) {
      qp->AddJacobian(row, Column(t + 1, i), 1.0);
      qp->AddJacobian(row, Column(t, i), -1.0);
      g_lo.push_back(-vlim_[i]);
      g_hi.push_back(vlim_[i]);
      ++row;
    }
  }
  qp->x_start.tail(slacks) = Eigen::Map<Eigen::VectorXd>(slack_start.data(), slacks);
  qp->g_lower = Eigen::Map<Eigen::VectorXd>(g_lo.data(), g_lo.size());
  qp->g_upper = Eigen::Map<Eigen::VectorXd>(g_hi.data(), g_hi.size());
}

// a distance's gradient over the free waypoints as row `row`; returns gradient . x0
double Solver::AddDistanceGradient(const State& st, const StateDistance& p,
                                   const Eigen::VectorXd& x0, int row,
                                   ipopt::QuadraticProgram* qp) const {
  double lhs0 = 0;
  for (int i = 0; i < dof_; ++i) {
    const int ca = Column(st.a, i);
    if (ca >= 0 && p.gradient_a[i] != 0) {
      qp->AddJacobian(row, ca, p.gradient_a[i]);
      lhs0 += p.gradient_a[i] * x0[ca];
    }
  }
  if (st.s > 0) {
    for (int i = 0; i < dof_; ++i) {
      const int cb = Column(st.a + 1, i);
      if (cb >= 0 && p.gradient_b[i] != 0) {
        qp->AddJacobian(row, cb, p.gradient_b[i]);
        lhs0 += p.gradient_b[i] * x0[cb];
      }
    }
  }
  return lhs0;
}

// the subproblem's model of the merit at q_new (x, from x0): path length, penalties to second
// order, and the linearized distances' violations
double Solver::ModelMerit(const Evaluation& e, const PenaltyModel& penalty, const Path& q_new,
                          const Eigen::VectorXd& x, const Eigen::VectorXd& x0) const {
  const double r2 = settings_.penalty_radius * settings_.penalty_radius;
  double model = 0;
  for (int t = 0; t + 1 < T_; ++t) model += (q_new[t + 1] - q_new[t]).squaredNorm();
  for (const auto& p : penalties_) {
    model += settings_.penalty_weight * std::exp(-(q_[p.waypoint] - p.q).squaredNorm() / (2 * r2));
  }
  model += penalty.gradient.dot(x - x0);
  for (int t = 1; t <= T_ - 2; ++t) {
    if (!penalty.curvature[t].size()) continue;
    const Eigen::VectorXd d = q_new[t] - q_[t];
    model += 0.5 * d.dot(penalty.curvature[t] * d);
  }
  double model_violation = 0;
  for (size_t k = 0; k < states_.size(); ++k) {
    const State& st = states_[k];
    const double target = Bound(st) + kTargetMargin;
    const Eigen::VectorXd da = q_new[st.a] - q_[st.a];
    const Eigen::VectorXd db =
        st.s > 0 ? Eigen::VectorXd(q_new[st.a + 1] - q_[st.a + 1]) : Eigen::VectorXd();
    for (const auto& p : e.pairs[k]) {
      double d = p.distance + p.gradient_a.dot(da);
      if (st.s > 0) d += p.gradient_b.dot(db);
      model_violation += std::max(0.0, target - d);
    }
  }
  return model + mu_ * model_violation;
}

std::vector<EdgeFailure> Solver::CheckEdges(const Path& q) const {
  StageTimer timer(edge_check_seconds_);
  std::vector<EdgeFailure> failures;
  for (int a = 0; a + 1 < T_; ++a) {
    const EdgeCheck check = checker_.CheckEdge(q[a], q[a + 1], settings_.edge_resolution);
    if (!check.valid) failures.push_back({a, check.first_hit});
  }
  return failures;
}

bool Solver::AddStates(const std::vector<EdgeFailure>& failures) {
  bool added = false;
  for (const auto& f : failures) {
    if (!(f.s > 0 && f.s < 1)) continue;
    int on_edge = 0;
    bool near = false;
    for (const auto& st : states_) {
      if (st.a == f.edge && st.s > 0) {
        ++on_edge;
        near = near || std::abs(st.s - f.s) < 1e-3;
      }
    }
    if (near || on_edge >= kMaxStatesPerEdge) continue;
    states_.push_back({f.edge, f.s});
    added = true;
  }
  return added;
}

TrajOptResult Solver::Finish(TrajOptStatus status, const std::string& message,
                             const Evaluation& e) const {
  TrajOptResult result;
  result.status = status;
  result.message = message;
  result.trajectory = TimeParameterize(q_, dt_);
  const double slow_dt = TorqueFeasibleDt(robot_, result.trajectory, settings_.torque_fraction);
  if (slow_dt > dt_) result.trajectory = TimeParameterize(q_, slow_dt);
  result.cost = e.cost;
  result.iterations = iterations_;
  result.qp_iterations = qp_iterations_;
  result.clearance.assign(T_, query_);
  result.clearance[0] = checker_.MinDistance(q_[0], query_);
  result.clearance[T_ - 1] = checker_.MinDistance(q_[T_ - 1], query_);
  for (size_t k = 0; k < states_.size(); ++k) {
    if (states_[k].s == 0) result.clearance[states_[k].a] = e.min_distance[k];
  }
  result.seconds = Seconds();
  result.distance_seconds = distance_seconds_;
  result.subproblem_seconds = subproblem_seconds_;
  result.edge_check_seconds = edge_check_seconds_;
  spdlog::info(
      "trajopt: {} after {} iterations ({} qp) in {:.1f} ms (distances {:.1f}, subproblems "
      "{:.1f}, edge checks {:.1f}), cost {:.4g}, min clearance {:.4f} m",
      ToString(status), iterations_, qp_iterations_, 1e3 * result.seconds, 1e3 * distance_seconds_,
      1e3 * subproblem_seconds_, 1e3 * edge_check_seconds_, result.cost,
      *std::min_element(result.clearance.begin(), result.clearance.end()));
  return result;
}

std::string Solver::ViolationMessage(const Evaluation& e) const {
  double worst = 0;
  int worst_state = -1;
  for (size_t k = 0; k < states_.size(); ++k) {
    const double v = Bound(states_[k]) - e.min_distance[k];
    if (v > worst) worst = v, worst_state = static_cast<int>(k);
  }
  std::string message = "converged with constraints violated";
  if (worst_state < 0) return message + ": an edge between waypoints collides";
  const State& st = states_[worst_state];
  const std::string where =
      st.s == 0 ? fmt::format("waypoint {}", st.a)
                : fmt::format("s = {:g} between waypoints {} and {}", st.s, st.a, st.a + 1);
  return fmt::format("{}: distance {:g} m < bound {:g} m at {}", message,
                     e.min_distance[worst_state], Bound(st), where);
}

Path Solver::ToPath(const double* x) const {
  Path q = q_;
  for (int t = 1; t <= T_ - 2; ++t) {
    q[t] = Eigen::Map<const Eigen::VectorXd>(x + Column(t, 0), dof_);
  }
  return q;
}

TrajOptResult Solver::RunSco() {
  Evaluation e = Evaluate(q_);
  int increases = 0;
  std::string stop;  // why the last inner loop ended
  while (true) {
    // sco at a fixed penalty: convexify, solve, accept or shrink, until the model stalls
    bool converged = Variables() == 0;
    while (!converged) {
      const bool out_of_time = OutOfTime();
      if (iterations_ >= settings_.max_iterations || out_of_time) {
        // a limit: success only if the current iterate already holds every constraint
        const TrajOptStatus limit =
            out_of_time ? TrajOptStatus::kTimeLimit : TrajOptStatus::kIterationLimit;
        const std::string what = out_of_time
                                     ? fmt::format("time limit {:g} s", time_limit_)
                                     : fmt::format("iteration limit {}", settings_.max_iterations);
        if (e.waypoints_ok && CheckEdges(q_).empty()) {
          return Finish(TrajOptStatus::kSuccess, "constraints hold; stopped at the " + what, e);
        }
        return Finish(limit, "reached the " + what + " with constraints violated", e);
      }
      ++iterations_;
      const double merit = Merit(e);
      Path q_new;
      double model = 0;
      int qp_iterations = 0;
      if (!SolveSubproblem(e, &q_new, &model, &qp_iterations)) {
        trust_ *= kTrustShrink;
        converged = trust_ < kMinTrust;
        stop = "subproblem failed";
        continue;
      }
      const double approx = merit - model;
      if (approx < std::max(kMinApproxImprove, settings_.cost_tolerance * e.cost)) {
        spdlog::debug(
            "trajopt: it {} mu {} trust {:.3g}: model improvement {:.3g} of {:.4g}, "
            "converged",
            iterations_, mu_, trust_, approx, merit);
        stop = "model improvement below tolerance";
        converged = true;
        break;
      }
      Evaluation e_new = Evaluate(q_new);
      const double exact = merit - Merit(e_new);
      const double ratio = exact / approx;
      spdlog::debug(
          "trajopt: it {} mu {} trust {:.3g} qp {}: merit {:.5g} -> {:.5g} (model "
          "{:.5g}), ratio {:.3f}, violation {:.4g} m",
          iterations_, mu_, trust_, qp_iterations, merit, Merit(e_new), model, ratio,
          e_new.violation);
      if (ratio > kImproveRatio) {
        q_ = std::move(q_new);
        e = std::move(e_new);
        trust_ = std::min(trust_ * kTrustExpand, kMaxTrust);
      } else {
        // shrink below the rejected step (a box larger than the step would give it again)
        double step = 0;
        for (int t = 1; t + 1 < T_; ++t) {
          step = std::max(step, (q_new[t] - q_[t]).cwiseAbs().maxCoeff());
        }
        trust_ = kTrustShrink * std::min(trust_, step);
        if (trust_ < kMinTrust) {
          stop = fmt::format("trust region below {:g} rad", kMinTrust);
          converged = true;
        }
      }
    }

    // converged at this penalty: done if the waypoints hold and every edge passes
    if (e.waypoints_ok) {
      const std::vector<EdgeFailure> failures = CheckEdges(q_);
      if (failures.empty()) return Finish(TrajOptStatus::kSuccess, "converged: " + stop, e);
      if (AddStates(failures)) {
        spdlog::debug("trajopt: {} edges collide, states added", failures.size());
        e = Evaluate(q_);
        trust_ = std::max(trust_, settings_.trust_region);
        continue;
      }
    }
    if (increases >= kMaxPenaltyIncreases || Variables() == 0) {
      const std::string message = ViolationMessage(e);
      return Finish(TrajOptStatus::kInfeasible, message, e);
    }
    ++increases;
    mu_ *= kPenaltyIncrease;
    trust_ = std::max(trust_, settings_.trust_region);
    spdlog::debug("trajopt: constraints violated at convergence, penalty -> {}", mu_);
  }
}

// one distance constraint of the whole nlp: a geom pair at a state
struct NlpRow {
  int state = 0;
  int geom_arm = -1;
  int geom_other = -1;
};

// the whole problem for ipopt: exact cost, distances of a fixed set of pairs (a pair beyond the
// query distance counts as the query distance, with zero gradient), linear velocity rows.
// distance curvature is not available: Hessian() is the cost's alone; RunNlp uses ipopt's
// limited-memory quasi-newton hessian instead (measured: more successes)
class WholeNlp : public ipopt::Nlp {
 public:
  WholeNlp(const Solver& solver, const std::vector<NlpRow>& rows) : s_(solver), rows_(rows) {
    const int nq = s_.Variables(), dof = s_.dof_, T = s_.T_;
    const double inf = std::numeric_limits<double>::infinity();
    x_lower.resize(nq);
    x_upper.resize(nq);
    x_start.resize(nq);
    for (int t = 1; t <= T - 2; ++t) {
      Eigen::VectorXd lo = s_.box_.lower, hi = s_.box_.upper;
      if (t == 1) {
        lo = lo.cwiseMax(s_.q_[0] - s_.vlim_);
        hi = hi.cwiseMin(s_.q_[0] + s_.vlim_);
      }
      if (t == T - 2) {
        lo = lo.cwiseMax(s_.q_[T - 1] - s_.vlim_);
        hi = hi.cwiseMin(s_.q_[T - 1] + s_.vlim_);
      }
      x_lower.segment(s_.Column(t, 0), dof) = lo.cwiseMin(s_.q_[t]);
      x_upper.segment(s_.Column(t, 0), dof) = hi.cwiseMax(s_.q_[t]);
      x_start.segment(s_.Column(t, 0), dof) = s_.q_[t];
    }
    const int velocity_rows = std::max(0, T - 3) * dof;
    g_lower.resize(rows_.size() + velocity_rows);
    g_upper.resize(rows_.size() + velocity_rows);
    int row = 0;
    for (const NlpRow& r : rows_) {
      const State& st = s_.states_[r.state];
      for (int w = 0; w < (st.s > 0 ? 2 : 1); ++w) {
        for (int i = 0; i < dof; ++i) {
          const int c = s_.Column(st.a + w, i);
          if (c < 0) continue;
          jac_row.push_back(row);
          jac_col.push_back(c);
        }
      }
      g_lower[row] = s_.Bound(st) + kTargetMargin;
      g_upper[row] = inf;
      ++row;
    }
    for (int t = 1; t + 1 <= T - 2; ++t) {
      for (int i = 0; i < dof; ++i) {
        jac_row.push_back(row);
        jac_col.push_back(s_.Column(t + 1, i));
        jac_row.push_back(row);
        jac_col.push_back(s_.Column(t, i));
        g_lower[row] = -s_.vlim_[i];
        g_upper[row] = s_.vlim_[i];
        ++row;
      }
    }
    // hessian: per waypoint a dense lower block (penalties) and the path's off-diagonal -2
    for (int t = 1; t <= T - 2; ++t) {
      for (int i = 0; i < dof; ++i) {
        for (int j = 0; j <= i; ++j) {
          hess_row.push_back(s_.Column(t, i));
          hess_col.push_back(s_.Column(t, j));
        }
      }
      if (t + 1 <= T - 2) {
        for (int i = 0; i < dof; ++i) {
          hess_row.push_back(s_.Column(t + 1, i));
          hess_col.push_back(s_.Column(t, i));
        }
      }
    }
  }

  double Objective(const double* x) override {
    return internal::TrajOptCost(s_.ToPath(x), s_.penalties_, s_.settings_);
  }
  void Gradient(const double* x, double* g) override {
    const Eigen::VectorXd full =
        internal::TrajOptCostGradient(s_.ToPath(x), s_.penalties_, s_.settings_);
    const int nq = s_.Variables();
    for (int k = 0; k < nq; ++k) g[k] = full[s_.dof_ + k];
  }
  void Constraints(const double* x, double* g) override {
    Update(x);
    int row = 0;
    for (size_t r = 0; r < rows_.size(); ++r) g[row++] = values_[r];
    const Path q = s_.ToPath(x);
    for (int t = 1; t + 1 <= s_.T_ - 2; ++t) {
      for (int i = 0; i < s_.dof_; ++i) g[row++] = q[t + 1][i] - q[t][i];
    }
  }
  void Jacobian(const double* x, double* values) override {
    Update(x);
    int k = 0;
    for (size_t r = 0; r < rows_.size(); ++r) {
      const State& st = s_.states_[rows_[r].state];
      for (int w = 0; w < (st.s > 0 ? 2 : 1); ++w) {
        const Eigen::VectorXd& g = w == 0 ? gradient_a_[r] : gradient_b_[r];
        for (int i = 0; i < s_.dof_; ++i) {
          if (s_.Column(st.a + w, i) >= 0) values[k++] = g[i];
        }
      }
    }
    for (int t = 1; t + 1 <= s_.T_ - 2; ++t) {
      for (int i = 0; i < s_.dof_; ++i) {
        values[k++] = 1.0;
        values[k++] = -1.0;
      }
    }
  }
  void Hessian(const double* x, double obj_factor, const double*, double* values) override {
    const int dof = s_.dof_, T = s_.T_;
    const Path q = s_.ToPath(x);
    const double r2 = s_.settings_.penalty_radius * s_.settings_.penalty_radius;
    int k = 0;
    for (int t = 1; t <= T - 2; ++t) {
      Eigen::MatrixXd block = 4.0 * Eigen::MatrixXd::Identity(dof, dof);
      for (const auto& p : s_.penalties_) {
        if (p.waypoint != t) continue;
        const Eigen::VectorXd u = q[t] - p.q;
        const double f = s_.settings_.penalty_weight * std::exp(-u.squaredNorm() / (2 * r2));
        block += f * (u * u.transpose() / (r2 * r2) - Eigen::MatrixXd::Identity(dof, dof) / r2);
      }
      for (int i = 0; i < dof; ++i) {
        for (int j = 0; j <= i; ++j) values[k++] = obj_factor * block(i, j);
      }
      if (t + 1 <= T - 2) {
        for (int i = 0; i < dof; ++i) values[k++] = -2.0 * obj_factor;
      }
    }
  }

  int evaluations() const { return evaluations_; }

 private:
  // distances and gradients of every row at x (cached for the last x)
  void Update(const double* x) {
    const int nq = s_.Variables();
    if (last_x_.size() == nq && std::equal(x, x + nq, last_x_.data())) return;
    last_x_ = Eigen::Map<const Eigen::VectorXd>(x, nq);
    ++evaluations_;
    const Path q = s_.ToPath(x);
    std::vector<std::vector<StateDistance>> pairs(s_.states_.size());
    std::vector<bool> done(s_.states_.size(), false);
    values_.resize(rows_.size());
    gradient_a_.resize(rows_.size());
    gradient_b_.resize(rows_.size());
    for (size_t r = 0; r < rows_.size(); ++r) {
      const int k = rows_[r].state;
      if (!done[k]) {
        const State& st = s_.states_[k];
        pairs[k] = internal::LinearizeState(s_.checker_, q, st.a, st.s, s_.query_);
        done[k] = true;
      }
      values_[r] = s_.query_;
      gradient_a_[r] = Eigen::VectorXd::Zero(s_.dof_);
      gradient_b_[r] = Eigen::VectorXd::Zero(s_.dof_);
      for (const auto& p : pairs[k]) {
        if (p.geom_arm == rows_[r].geom_arm && p.geom_other == rows_[r].geom_other) {
          values_[r] = p.distance;
          gradient_a_[r] = p.gradient_a;
          gradient_b_[r] = p.gradient_b;
        }
      }
    }
  }

  const Solver& s_;
  const std::vector<NlpRow>& rows_;
  Eigen::VectorXd last_x_;
  std::vector<double> values_;
  std::vector<Eigen::VectorXd> gradient_a_, gradient_b_;
  int evaluations_ = 0;
};

TrajOptResult Solver::RunNlp() {
  Evaluation e = Evaluate(q_);
  std::vector<NlpRow> rows;
  // adds every pair within the query distance at the current iterate that is not a row yet
  auto add_rows = [&](const Evaluation& ev) {
    int added = 0;
    for (size_t k = 0; k < ev.pairs.size(); ++k) {
      for (const auto& p : ev.pairs[k]) {
        const bool known = std::any_of(rows.begin(), rows.end(), [&](const NlpRow& r) {
          return r.state == static_cast<int>(k) && r.geom_arm == p.geom_arm &&
                 r.geom_other == p.geom_other;
        });
        if (!known) {
          rows.push_back({static_cast<int>(k), p.geom_arm, p.geom_other});
          ++added;
        }
      }
    }
    return added;
  };
  add_rows(e);
  for (int round = 0;; ++round) {
    if (Variables() > 0) {
      WholeNlp nlp(*this, rows);
      ipopt::Options options;
      options.tol = 1e-5;
      options.acceptable_tol = 1e-3;
      options.constr_viol_tol = 1e-6;
      options.max_iter = std::max(1, 10 * settings_.max_iterations - iterations_);
      options.max_cpu_time = std::max(1e-3, stop_.seconds_left());
      options.mu_init = 1e-2;
      options.limited_memory = true;
      ipopt::Result r;
      {
        StageTimer timer(subproblem_seconds_);
        r = ipopt::Solve(nlp, options);
      }
      iterations_ += r.iterations;
      qp_iterations_ += r.iterations;
      spdlog::debug(
          "trajopt nlp: round {} with {} rows: {} after {} iterations, {} "
          "evaluations",
          round, rows.size(), r.message, r.iterations, nlp.evaluations());
      q_ = ToPath(r.x.data());
      for (int t = 1; t + 1 < T_; ++t) {
        q_[t] = q_[t].cwiseMax(box_.lower).cwiseMin(box_.upper);
      }
      e = Evaluate(q_);
    }
    if (e.waypoints_ok) {
      const std::vector<EdgeFailure> failures = CheckEdges(q_);
      if (failures.empty()) {
        return Finish(TrajOptStatus::kSuccess,
                      fmt::format("nlp converged after {} rounds", round + 1), e);
      }
      AddStates(failures);
      e = Evaluate(q_);
    }
    if (OutOfTime()) {
      return Finish(TrajOptStatus::kTimeLimit, "reached the time limit with constraints violated",
                    e);
    }
    if (iterations_ >= 10 * settings_.max_iterations) {
      return Finish(TrajOptStatus::kIterationLimit,
                    "reached the iteration limit with constraints violated", e);
    }
    if (add_rows(e) == 0 || round >= 4 || Variables() == 0) {
      return Finish(TrajOptStatus::kInfeasible, ViolationMessage(e), e);
    }
  }
}

// checks the problem; returns an empty string when it is valid
std::string Validate(const Robot& robot, const CollisionChecker& checker,
                     const TrajOptProblem& problem, const TrajOptSettings& s) {
  const int dof = robot.dof();
  auto check_q = [&](const Eigen::VectorXd& q, const std::string& what,
                     bool limits) -> std::string {
    if (q.size() != dof) {
      return fmt::format("{} has size {}, expected {}", what, q.size(), dof);
    }
    for (int i = 0; i < dof; ++i) {
      if (!std::isfinite(q[i])) return fmt::format("{}[{}] is not finite", what, i);
      if (limits &&
          (q[i] < robot.lower_limits()[i] - 1e-9 || q[i] > robot.upper_limits()[i] + 1e-9)) {
        return fmt::format("{}[{}] = {:g} rad is outside the {} limits [{:g}, {:g}]", what, i, q[i],
                           robot.joint_names()[i], robot.lower_limits()[i],
                           robot.upper_limits()[i]);
      }
    }
    return "";
  };
  // settings
  if (s.waypoints < 2) return fmt::format("settings.waypoints = {} < 2", s.waypoints);
  auto positive = [](double v) { return v > 0 && std::isfinite(v); };
  auto nonnegative = [](double v) { return v >= 0 && std::isfinite(v); };
  if (!nonnegative(s.safety_distance)) {
    return fmt::format("settings.safety_distance = {:g} m is not >= 0", s.safety_distance);
  }
  if (!positive(s.velocity_fraction)) {
    return fmt::format("settings.velocity_fraction = {:g} is not > 0", s.velocity_fraction);
  }
  if (!nonnegative(s.joint_limit_margin)) {
    return fmt::format("settings.joint_limit_margin = {:g} rad is not >= 0", s.joint_limit_margin);
  }
  if (!(s.torque_fraction > 0 && s.torque_fraction <= 1)) {
    return fmt::format("settings.torque_fraction = {:g} is not in (0, 1]", s.torque_fraction);
  }
  if (!positive(s.min_dt)) return fmt::format("settings.min_dt = {:g} s is not > 0", s.min_dt);
  if (!nonnegative(s.penalty_weight)) {
    return fmt::format("settings.penalty_weight = {:g} is not >= 0", s.penalty_weight);
  }
  if (!positive(s.penalty_radius)) {
    return fmt::format("settings.penalty_radius = {:g} rad is not > 0", s.penalty_radius);
  }
  if (!positive(s.edge_resolution)) {
    return fmt::format("settings.edge_resolution = {:g} m is not > 0", s.edge_resolution);
  }
  if (s.max_iterations < 0) {
    return fmt::format("settings.max_iterations = {} is negative", s.max_iterations);
  }
  if (!positive(s.time_limit)) {
    return fmt::format("settings.time_limit = {:g} s is not > 0", s.time_limit);
  }
  if (!nonnegative(s.query_margin)) {
    return fmt::format("settings.query_margin = {:g} m is not >= 0", s.query_margin);
  }
  if (!positive(s.trust_region)) {
    return fmt::format("settings.trust_region = {:g} rad is not > 0", s.trust_region);
  }
  if (!nonnegative(s.cost_tolerance)) {
    return fmt::format("settings.cost_tolerance = {:g} is not >= 0", s.cost_tolerance);
  }
  if (!positive(s.initial_penalty)) {
    return fmt::format("settings.initial_penalty = {:g} is not > 0", s.initial_penalty);
  }
  for (int i = 0; i < dof; ++i) {
    if (!positive(robot.velocity_limits()[i])) {
      return fmt::format("robot velocity limit of {} = {:g} rad/s is not > 0",
                         robot.joint_names()[i], robot.velocity_limits()[i]);
    }
  }
  // problem
  std::string why = check_q(problem.start, "start", true);
  if (why.empty()) why = check_q(problem.goal, "goal", true);
  if (!why.empty()) return why;
  if (problem.seed.size() < 2) {
    return fmt::format("seed has {} configurations, expected >= 2", problem.seed.size());
  }
  for (size_t k = 0; k < problem.seed.size(); ++k) {
    why = check_q(problem.seed[k], fmt::format("seed[{}]", k), false);
    if (!why.empty()) return why;
  }
  const int T = s.waypoints;
  if (!problem.hit_in.empty() && static_cast<int>(problem.hit_in.size()) != T) {
    return fmt::format("hit_in has size {}, expected 0 or {} (settings.waypoints)",
                       problem.hit_in.size(), T);
  }
  const double max_query = checker.settings().max_query_distance;
  for (size_t t = 0; t < problem.hit_in.size(); ++t) {
    const double h = problem.hit_in[t];
    if (!nonnegative(h)) {
      return fmt::format("hit_in[{}] = {:g} m is not >= 0", t, h);
    }
    if (s.safety_distance + h + kTargetMargin >= max_query) {
      return fmt::format(
          "hit_in[{}] = {:g} m plus safety_distance {:g} m reaches the checker's "
          "max_query_distance {:g} m",
          t, h, s.safety_distance, max_query);
    }
  }
  if (s.safety_distance + kTargetMargin >= max_query) {
    return fmt::format(
        "settings.safety_distance = {:g} m reaches the checker's max_query_distance {:g} m",
        s.safety_distance, max_query);
  }
  for (size_t k = 0; k < problem.penalties.size(); ++k) {
    const auto& p = problem.penalties[k];
    const std::string name = fmt::format("penalties[{}]", k);
    if (p.waypoint < 0 || p.waypoint >= T) {
      return fmt::format("{}.waypoint = {} is outside [0, {}]", name, p.waypoint, T - 1);
    }
    why = check_q(p.q, name + ".q", false);
    if (!why.empty()) return why;
  }
  return "";
}

}  // namespace

TrajOptResult SolveTrajOpt(const CollisionChecker& checker, const TrajOptProblem& problem,
                           const TrajOptSettings& settings, const Context& context) {
  const Clock::time_point start_time = Clock::now();
  const double time_limit = std::min(settings.time_limit, context.stop.seconds_left());
  const Termination stop = context.stop.Within(settings.time_limit);
  const Robot& robot = checker.robot();
  const std::string invalid = Validate(robot, checker, problem, settings);
  if (!invalid.empty()) {
    spdlog::info("trajopt: invalid input: {}", invalid);
    TrajOptResult result;
    result.status = TrajOptStatus::kInvalidInput;
    result.message = "SolveTrajOpt: " + invalid;
    return result;
  }
  const int T = settings.waypoints;
  std::vector<double> hit = problem.hit_in.empty() ? std::vector<double>(T, 0.0) : problem.hit_in;
  const double max_hit = *std::max_element(hit.begin(), hit.end());
  const double query = std::min(checker.settings().max_query_distance,
                                settings.safety_distance + max_hit + settings.query_margin);

  // initial waypoints: start, the seed, goal (ends not repeated); kept as they are when that
  // makes T waypoints (a previous solution keeps its waypoint numbering, which hit_in and the
  // penalties refer to), else resampled evenly by arc length; interior clamped to the joint
  // box (a per-joint clamp to a box holding both ends never lengthens a step)
  Path path;
  path.push_back(problem.start);
  for (const auto& q : problem.seed) {
    if ((q - path.back()).norm() > 1e-12) path.push_back(q);
  }
  if ((problem.goal - path.back()).norm() > 1e-12 || path.size() < 2) path.push_back(problem.goal);
  const Path even = Resample(path, T);
  Path q = static_cast<int>(path.size()) == T ? path : even;
  q.front() = problem.start;
  q.back() = problem.goal;
  const JointBox box =
      InteriorBox(robot, problem.start, problem.goal, settings.joint_limit_margin);
  for (int t = 1; t + 1 < T; ++t) q[t] = q[t].cwiseMax(box.lower).cwiseMin(box.upper);

  // dt: the evenly resampled path uses at most 2/3 of the velocity limit, leaving the optimizer
  // room to lengthen steps around obstacles; the initial waypoints must satisfy it too
  auto max_step = [&](const Path& p) {
    double step = 0;
    for (size_t t = 0; t + 1 < p.size(); ++t) {
      step = std::max(step, ((p[t + 1] - p[t]).cwiseAbs().array() /
                             (settings.velocity_fraction * robot.velocity_limits().array()))
                                .maxCoeff());
    }
    return step;
  };
  const double dt = std::max({settings.min_dt, 1.5 * max_step(even), max_step(q)});

  // a start or goal in collision cannot be repaired here
  for (const auto* end : {&problem.start, &problem.goal}) {
    if (checker.InCollision(*end)) {
      const auto pairs = checker.CollidingPairs(*end);
      const std::string what = end == &problem.start ? "start" : "goal";
      std::string message = "SolveTrajOpt: " + what + " is in collision";
      if (!pairs.empty()) message += " (" + pairs[0].first + " with " + pairs[0].second + ")";
      TrajOptResult result;
      result.status = TrajOptStatus::kInfeasible;
      result.message = message;
      result.trajectory = TimeParameterize(q, dt);
      result.cost = internal::TrajOptCost(q, problem.penalties, settings);
      result.clearance.resize(T);
      for (int t = 0; t < T; ++t) result.clearance[t] = checker.MinDistance(q[t], query);
      result.seconds = Since(start_time);
      spdlog::info("trajopt: infeasible: {}", message);
      return result;
    }
  }

  Solver solver(checker, problem, settings, std::move(q), box, dt, std::move(hit), query,
                start_time, stop, time_limit);
  return settings.whole_nlp ? solver.RunNlp() : solver.RunSco();
}

}  // namespace pchekov
