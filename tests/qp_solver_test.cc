#include "../src/qp_solver.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "pchekov/error.h"

namespace pchekov::qp {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// 0.5 |x - p|^2 = 0.5 x^T x - p^T x + const over n free variables, no rows yet
ipopt::QuadraticProgram DistanceTo(const Eigen::VectorXd& p) {
  ipopt::QuadraticProgram qp;
  const int n = static_cast<int>(p.size());
  for (int i = 0; i < n; ++i) qp.AddHessian(i, i, 1.0);
  qp.c = -p;
  qp.x_lower = Eigen::VectorXd::Constant(n, -kInf);
  qp.x_upper = Eigen::VectorXd::Constant(n, kInf);
  qp.x_start = Eigen::VectorXd::Zero(n);
  qp.g_lower.resize(0);
  qp.g_upper.resize(0);
  return qp;
}

// the largest violation of x's bounds and rows
double Violation(const ipopt::QuadraticProgram& qp, const Eigen::VectorXd& x) {
  double worst = 0;
  for (int i = 0; i < qp.num_variables(); ++i) {
    worst = std::max({worst, qp.x_lower[i] - x[i], x[i] - qp.x_upper[i]});
  }
  Eigen::VectorXd g = Eigen::VectorXd::Zero(qp.num_constraints());
  for (size_t k = 0; k < qp.jac_row.size(); ++k)
    g[qp.jac_row[k]] += qp.jac_val[k] * x[qp.jac_col[k]];
  for (int r = 0; r < qp.num_constraints(); ++r) {
    worst = std::max({worst, qp.g_lower[r] - g[r], g[r] - qp.g_upper[r]});
  }
  return worst;
}

TEST(QpSolver, UnconstrainedMinimumSolvesTheLinearSystem) {
  // 0.5 x^T [[2, 1], [1, 2]] x - (2, 4) x: the gradient vanishes at H^-1 (2, 4) = (0, 2)
  ipopt::QuadraticProgram qp = DistanceTo(Eigen::Vector2d(2, 4));
  qp.hess_val = {2, 2};
  qp.AddHessian(1, 0, 1);
  const ipopt::Result r = Solve(qp);
  ASSERT_TRUE(r.solved) << r.message;
  EXPECT_NEAR(r.x[0], 0, 1e-9);
  EXPECT_NEAR(r.x[1], 2, 1e-9);
  EXPECT_NEAR(r.objective, -4, 1e-9);  // -0.5 (2, 4) H^-1 (2, 4)
}

TEST(QpSolver, ProjectsOntoBoundsAndARow) {
  // the point of {x >= 0, x0 + x1 + x2 <= 1} nearest to p = (0.8, 0.6, -0.3): x2 = 0 on its
  // bound, and on the face x0 + x1 = 1 the projection subtracts (0.8 + 0.6 - 1) / 2 from both
  ipopt::QuadraticProgram qp = DistanceTo(Eigen::Vector3d(0.8, 0.6, -0.3));
  qp.x_lower.setZero();
  qp.x_start = Eigen::Vector3d(5, -2, 3);  // infeasible: the start need not be feasible
  for (int i = 0; i < 3; ++i) qp.AddJacobian(0, i, 1.0);
  qp.g_lower = Eigen::VectorXd::Constant(1, -kInf);
  qp.g_upper = Eigen::VectorXd::Constant(1, 1.0);
  const ipopt::Result r = Solve(qp);
  ASSERT_TRUE(r.solved) << r.message;
  EXPECT_NEAR(r.x[0], 0.6, 1e-7);
  EXPECT_NEAR(r.x[1], 0.4, 1e-7);
  EXPECT_NEAR(r.x[2], 0.0, 1e-7);
  EXPECT_LE(Violation(qp, r.x), 1e-8);
}

TEST(QpSolver, HoldsAnEqualityRow) {
  // min 0.5 |x|^2 subject to x0 + 2 x1 = 1: x = (1, 2) / 5
  ipopt::QuadraticProgram qp = DistanceTo(Eigen::Vector2d::Zero());
  qp.AddJacobian(0, 0, 1.0);
  qp.AddJacobian(0, 1, 2.0);
  qp.g_lower = qp.g_upper = Eigen::VectorXd::Constant(1, 1.0);
  const ipopt::Result r = Solve(qp);
  ASSERT_TRUE(r.solved) << r.message;
  EXPECT_NEAR(r.x[0], 0.2, 1e-7);
  EXPECT_NEAR(r.x[1], 0.4, 1e-7);
}

// TrajOpt's shape: waypoints in a chain (path-length Hessian), box bounds around a start,
// velocity rows, sparse distance rows, and an l1 slack column for each row the start violates
ipopt::QuadraticProgram RandomTrajOptLikeQp(std::mt19937_64& rng, int waypoints, int dof,
                                            int distance_rows) {
  std::uniform_real_distribution<double> u(-1, 1);
  const int nq = waypoints * dof;
  Eigen::VectorXd x0(nq);
  for (int i = 0; i < nq; ++i) x0[i] = u(rng);
  struct Row {
    std::vector<std::pair<int, double>> entries;
    double lower;
  };
  std::vector<Row> rows;
  int slacks = 0;
  for (int k = 0; k < distance_rows; ++k) {
    const int t = std::uniform_int_distribution<int>(0, waypoints - 1)(rng);
    Row row;
    double at_start = 0;
    for (int i = 0; i < dof; ++i) {
      row.entries.emplace_back(t * dof + i, u(rng));
      at_start += row.entries.back().second * x0[t * dof + i];
    }
    row.lower = at_start + 0.1 * u(rng);  // about half of them violated at x0
    slacks += row.lower > at_start;
    rows.push_back(row);
  }
  ipopt::QuadraticProgram qp;
  const int n = nq + slacks;
  qp.c = Eigen::VectorXd::Zero(n);
  qp.x_lower.resize(n);
  qp.x_upper.resize(n);
  qp.x_start.resize(n);
  for (int t = 0; t < waypoints; ++t) {
    for (int i = 0; i < dof; ++i) {
      const int c = t * dof + i;
      qp.AddHessian(c, c, 4.0);
      if (t + 1 < waypoints) qp.AddHessian(c + dof, c, -2.0);
      qp.c[c] = u(rng);
      qp.x_lower[c] = x0[c] - 0.3;
      qp.x_upper[c] = x0[c] + 0.3;
      qp.x_start[c] = x0[c];
    }
  }
  std::vector<double> lo, hi;
  int slack = nq;
  for (const Row& row : rows) {
    double at_start = 0;
    for (const auto& [c, v] : row.entries) {
      qp.AddJacobian(static_cast<int>(lo.size()), c, v);
      at_start += v * x0[c];
    }
    if (row.lower > at_start) {
      qp.AddJacobian(static_cast<int>(lo.size()), slack, 1.0);
      qp.c[slack] = 10.0;  // the l1 penalty
      qp.x_lower[slack] = 0;
      qp.x_upper[slack] = kInf;
      qp.x_start[slack] = row.lower - at_start;
      ++slack;
    }
    lo.push_back(row.lower);
    hi.push_back(kInf);
  }
  for (int t = 0; t + 1 < waypoints; ++t) {
    for (int i = 0; i < dof; ++i) {
      qp.AddJacobian(static_cast<int>(lo.size()), (t + 1) * dof + i, 1.0);
      qp.AddJacobian(static_cast<int>(lo.size()), t * dof + i, -1.0);
      const double step = x0[(t + 1) * dof + i] - x0[t * dof + i];
      lo.push_back(std::min(-0.5, step));
      hi.push_back(std::max(0.5, step));
    }
  }
  qp.g_lower = Eigen::Map<Eigen::VectorXd>(lo.data(), lo.size());
  qp.g_upper = Eigen::Map<Eigen::VectorXd>(hi.data(), hi.size());
  return qp;
}

// the number of finite bounds and row sides: the inequalities the solver keeps
int Inequalities(const ipopt::QuadraticProgram& qp) {
  int count = 0;
  for (int i = 0; i < qp.num_variables(); ++i) {
    count += std::isfinite(qp.x_lower[i]) + std::isfinite(qp.x_upper[i]);
  }
  for (int r = 0; r < qp.num_constraints(); ++r) {
    count += std::isfinite(qp.g_lower[r]) + std::isfinite(qp.g_upper[r]);
  }
  return count;
}

TEST(QpSolver, MatchesIpoptOnTrajOptShapedProblems) {
  std::mt19937_64 rng(7);
  ipopt::Options tight;
  tight.quadratic = true;
  tight.tol = 1e-10;
  tight.acceptable_tol = 1e-10;
  tight.constr_viol_tol = 1e-10;
  tight.max_iter = 500;
  const int waypoints = 8, dof = 7, nq = waypoints * dof;
  // the path-length Hessian's smallest eigenvalue on the waypoints: 4 (1 - cos(pi / (W + 1)))
  const double lambda = 4 * (1 - std::cos(M_PI / (waypoints + 1)));
  const Options options;
  for (int trial = 0; trial < 20; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const ipopt::QuadraticProgram qp = RandomTrajOptLikeQp(rng, waypoints, dof, 40);
    const ipopt::Result ours = Solve(qp, options);
    ipopt::QuadraticProgram copy = qp;
    const ipopt::Result reference = ipopt::Solve(copy, tight);
    ASSERT_TRUE(ours.solved) << ours.message;
    ASSERT_TRUE(reference.solved) << reference.message;
    EXPECT_LE(Violation(qp, ours.x), 1e-7);
    // at the stopping rule the duality gap, m times the mean complementarity, bounds how far
    // the objective is above the optimum; by strong convexity on the waypoints,
    // |x - x*|^2 <= 2 gap / lambda there
    const double gap = Inequalities(qp) * options.tolerance * (1 + std::abs(reference.objective));
    EXPECT_GE(ours.objective, reference.objective - 1e-6);
    EXPECT_LE(ours.objective, reference.objective + gap);
    EXPECT_LE((ours.x.head(nq) - reference.x.head(nq)).norm(), std::sqrt(2 * gap / lambda));
    EXPECT_LT(ours.iterations, 40);
  }
}

TEST(QpSolver, ReportsAnInfeasibleProblemWithoutThrowing) {
  // x >= 1 and x <= 0
  ipopt::QuadraticProgram qp = DistanceTo(Eigen::VectorXd::Zero(1));
  qp.x_lower[0] = 1;
  qp.AddJacobian(0, 0, 1.0);
  qp.g_lower = Eigen::VectorXd::Constant(1, -kInf);
  qp.g_upper = Eigen::VectorXd::Zero(1);
  Options options;
  options.max_iterations = 60;
  const ipopt::Result r = Solve(qp, options);
  EXPECT_FALSE(r.solved);
  EXPECT_FALSE(r.message.empty());
  EXPECT_EQ(r.x.size(), 1);
}

TEST(QpSolver, RejectsInconsistentProblems) {
  ipopt::QuadraticProgram qp = DistanceTo(Eigen::Vector2d(1, 2));
  qp.c.resize(3);
  EXPECT_THROW(Solve(qp), Error);
  qp = DistanceTo(Eigen::Vector2d(1, 2));
  qp.AddHessian(0, 1, 0.5);  // above the diagonal
  try {
    Solve(qp);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("lower triangle"), std::string::npos) << e.what();
  }
  qp = DistanceTo(Eigen::Vector2d(1, 2));
  qp.AddJacobian(0, 2, 1.0);  // column 2 of 2 variables
  qp.g_lower = qp.g_upper = Eigen::VectorXd::Zero(1);
  EXPECT_THROW(Solve(qp), Error);
}

}  // namespace
}  // namespace pchekov::qp
