// Private adapter: a small sparse NLP interface solved with Ipopt. Ipopt's headers stay in
// ipopt_solver.cc so that no other file (and no public header) depends on them.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace pchekov::ipopt {

// minimize f(x) subject to x_lower <= x <= x_upper, g_lower <= g(x) <= g_upper, with sparse
// triplet structures for the constraint Jacobian and the lower triangle of the Lagrangian
// Hessian (no duplicate entries). Infinite bounds are +-infinity.
class Nlp {
 public:
  virtual ~Nlp() = default;

  int num_variables() const { return static_cast<int>(x_lower.size()); }
  int num_constraints() const { return static_cast<int>(g_lower.size()); }

  virtual double Objective(const double* x) = 0;
  virtual void Gradient(const double* x, double* gradient) = 0;
  virtual void Constraints(const double* x, double* g) = 0;
  virtual void Jacobian(const double* x, double* values) = 0;  // in jac_row/jac_col order
  // obj_factor * hess f + sum_j lambda_j hess g_j, in hess_row/hess_col order (exact hessian
  // mode only)
  virtual void Hessian(const double* x, double obj_factor, const double* lambda,
                       double* values) = 0;

  Eigen::VectorXd x_lower, x_upper, x_start;
  Eigen::VectorXd g_lower, g_upper;

  std::vector<int> jac_row, jac_col;
  std::vector<int> hess_row, hess_col;
};

// A convex quadratic program 0.5 x^T H x + c^T x with linear rows and box bounds, assembled
// triplet by triplet (TrajOpt's convex subproblem).
class QuadraticProgram : public Nlp {
 public:
  std::vector<double> hess_val;  // lower triangle of H, at hess_row/hess_col
  std::vector<double> jac_val;   // the rows' coefficients, at jac_row/jac_col
  Eigen::VectorXd c;

  double Objective(const double* x) override;
  void Gradient(const double* x, double* gradient) override;
  void Constraints(const double* x, double* g) override;
  void Jacobian(const double* x, double* values) override;
  void Hessian(const double* x, double obj_factor, const double* lambda, double* values) override;

  void AddJacobian(int row, int col, double value);
  void AddHessian(int row, int col, double value);
  // out += H x (num_variables each)
  void AddHessianTimes(const double* x, double* out) const;
};

struct Options {
  double tol = 1e-7;              // ipopt tol (scaled kkt error)
  double acceptable_tol = 1e-5;   // ipopt acceptable_tol
  double constr_viol_tol = 1e-7;  // ipopt constr_viol_tol
  int max_iter = 200;             // ipopt max_iter
  double max_cpu_time = 1e6;      // ipopt max_cpu_time (s)
  bool quadratic = false;         // constant hessian and linear constraints (mehrotra)
  bool limited_memory = false;    // quasi-newton hessian instead of Hessian()
  double mu_init = 0.1;           // ipopt mu_init (initial barrier parameter)
  int min_refinement_steps = 0;   // ipopt min_refinement_steps (each costs a mumps solve)
};

// For a QuadraticProgram whose solution is a step that only needs to be good, not exact (TrajOpt's
// subproblems): constant derivatives with Mehrotra's predictor-corrector, loose optimality.
Options StepOptions();

struct Result {
  bool solved = false;  // ipopt reported an optimal or acceptable point
  int status = 0;       // ipopt ApplicationReturnStatus
  std::string message;  // status as text
  Eigen::VectorXd x;    // final point (num_variables)
  double objective = 0;
  int iterations = 0;
};

// Solves `nlp` with Ipopt (print_level 0, no banner). Ipopt 3.11 with MUMPS (dmumps_seq) is not
// reentrant, so calls from different threads are serialized by a process-wide mutex; the
// callbacks run under that mutex too.
Result Solve(Nlp& nlp, const Options& options);

}  // namespace pchekov::ipopt
