// Private: a primal-dual interior-point solver for convex quadratic programs, for TrajOpt's SCO
// subproblems. They are small and sparse (a few hundred variables and rows, 7 or 14 nonzeros per
// distance row), and change structure on every call, where Ipopt spends most of its time in
// MUMPS; this solver factors the normal equations with a sparse Cholesky instead.
#pragma once

#include "ipopt_solver.h"

namespace pchekov::qp {

struct Options {
  // converged when the primal and dual residuals (infinity norm, relative to 1 + the largest
  // bound or cost coefficient) and the mean complementarity (relative to 1 + |objective|) are
  // all below this
  double tolerance = 1e-8;
  int max_iterations = 100;
};

// Minimizes 0.5 x^T H x + c^T x subject to x_lower <= x <= x_upper and g_lower <= J x <= g_upper
// (infinite bounds are +-infinity; H must be positive semi-definite and positive definite on
// the directions no bound limits) by Mehrotra's predictor-corrector method. x_start is the
// first iterate; it need not be feasible. `solved` is false, with the reason in `message`, when
// the iteration limit is reached or the normal equations cannot be factored (an infeasible or
// unbounded problem ends so). Thread-safe. Throws pchekov::Error for inconsistent sizes.
ipopt::Result Solve(const ipopt::QuadraticProgram& qp, const Options& options = {});

}  // namespace pchekov::qp
