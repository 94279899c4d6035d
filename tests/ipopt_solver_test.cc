#include "../src/ipopt_solver.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace pchekov::ipopt {
namespace {

// minimize (x0 - 1)^2 + (x1 - 2)^2 + x0 x1 = 0.5 x^T [[2, 1], [1, 2]] x - 2 x0 - 4 x1 + 5
QuadraticProgram TwoVariableQp() {
  QuadraticProgram qp;
  qp.c = Eigen::Vector2d(-2, -4);
  qp.AddHessian(0, 0, 2);
  qp.AddHessian(1, 0, 1);
  qp.AddHessian(1, 1, 2);
  const double inf = std::numeric_limits<double>::infinity();
  qp.x_lower = Eigen::Vector2d(-inf, -inf);
  qp.x_upper = Eigen::Vector2d(inf, inf);
  qp.x_start = Eigen::Vector2d(0.3, -0.2);
  return qp;
}

TEST(QuadraticProgram, ObjectiveGradientAndRowsMatchTheirFormulas) {
  QuadraticProgram qp = TwoVariableQp();
  qp.AddJacobian(0, 0, 1);
  qp.AddJacobian(0, 1, -3);
  qp.g_lower = Eigen::VectorXd::Zero(1);
  qp.g_upper = Eigen::VectorXd::Zero(1);
  const double x[] = {0.5, -1.5};
  EXPECT_DOUBLE_EQ(qp.Objective(x), 0.25 + 12.25 - 0.75 - 5);  // f without its constant
  double g[2];
  qp.Gradient(x, g);
  EXPECT_DOUBLE_EQ(g[0], 2 * (0.5 - 1) - 1.5);
  EXPECT_DOUBLE_EQ(g[1], 2 * (-1.5 - 2) + 0.5);
  double row[1];
  qp.Constraints(x, row);
  EXPECT_DOUBLE_EQ(row[0], 0.5 + 4.5);
}

// unconstrained: the gradient vanishes at x = H^-1 (2, 4) = (0, 2)
TEST(QuadraticProgram, StepOptionsFindTheUnconstrainedMinimum) {
  QuadraticProgram qp = TwoVariableQp();
  const Result r = Solve(qp, StepOptions());
  ASSERT_TRUE(r.solved) << r.message;
  EXPECT_NEAR(r.x[0], 0, 1e-4);
  EXPECT_NEAR(r.x[1], 2, 1e-4);
  EXPECT_GT(r.iterations, 0);
}

// with x0 + x1 <= 1 and x1 <= 0.8 active: on x1 = 0.8, the minimum over x0 of
// (x0 - 1)^2 + 0.8 x0 is at x0 = 0.6, which keeps x0 + x1 = 1.4 > 1, so the row binds as well:
// x = (0.2, 0.8)
TEST(QuadraticProgram, StepOptionsHoldRowsAndBounds) {
  QuadraticProgram qp = TwoVariableQp();
  qp.x_upper[1] = 0.8;
  qp.AddJacobian(0, 0, 1);
  qp.AddJacobian(0, 1, 1);
  qp.g_lower = Eigen::VectorXd::Constant(1, -std::numeric_limits<double>::infinity());
  qp.g_upper = Eigen::VectorXd::Constant(1, 1.0);
  const Result r = Solve(qp, StepOptions());
  ASSERT_TRUE(r.solved) << r.message;
  EXPECT_NEAR(r.x[0], 0.2, 1e-3);
  EXPECT_NEAR(r.x[1], 0.8, 1e-3);
  EXPECT_LE(r.x[0] + r.x[1], 1 + 1e-6);
}

}  // namespace
}  // namespace pchekov::ipopt
