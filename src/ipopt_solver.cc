#include "ipopt_solver.h"

#include <spdlog/fmt/fmt.h>

#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>
#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>

#include "pchekov/error.h"

namespace pchekov::ipopt {
namespace {

using Ipopt::Index;
using Ipopt::Number;

constexpr double kIpoptInfinity = 2e19;  // beyond ipopt's default nlp_*_bound_inf (1e19)

double ToIpopt(double bound) {
  if (bound == std::numeric_limits<double>::infinity()) return kIpoptInfinity;
  if (bound == -std::numeric_limits<double>::infinity()) return -kIpoptInfinity;
  return bound;
}

// the tnlp view of an Nlp
class Adapter : public Ipopt::TNLP {
 public:
  Adapter(Nlp& nlp, bool hessian, Result& result) : nlp_(nlp), hessian_(hessian), result_(result) {}

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = nlp_.num_variables();
    m = nlp_.num_constraints();
    nnz_jac_g = static_cast<Index>(nlp_.jac_row.size());
    nnz_h_lag = hessian_ ? static_cast<Index>(nlp_.hess_row.size()) : 0;
    index_style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l,
                       Number* g_u) override {
    for (Index i = 0; i < n; ++i) {
      x_l[i] = ToIpopt(nlp_.x_lower[i]);
      x_u[i] = ToIpopt(nlp_.x_upper[i]);
    }
    for (Index j = 0; j < m; ++j) {
      g_l[j] = ToIpopt(nlp_.g_lower[j]);
      g_u[j] = ToIpopt(nlp_.g_upper[j]);
    }
    return true;
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number*, Number*, Index,
                          bool init_lambda, Number*) override {
    if (!init_x || init_z || init_lambda) return false;
    for (Index i = 0; i < n; ++i) x[i] = nlp_.x_start[i];
    return true;
  }

  bool eval_f(Index, const Number* x, bool, Number& obj_value) override {
    obj_value = nlp_.Objective(x);
    return std::isfinite(obj_value);
  }
  bool eval_grad_f(Index, const Number* x, bool, Number* grad_f) override {
    nlp_.Gradient(x, grad_f);
    return true;
  }
  bool eval_g(Index, const Number* x, bool, Index, Number* g) override {
    nlp_.Constraints(x, g);
    return true;
  }
  bool eval_jac_g(Index, const Number* x, bool, Index, Index nele_jac, Index* i_row, Index* j_col,
                  Number* values) override {
    if (!values) {
      for (Index k = 0; k < nele_jac; ++k) {
        i_row[k] = nlp_.jac_row[k];
        j_col[k] = nlp_.jac_col[k];
      }
    } else {
      nlp_.Jacobian(x, values);
    }
    return true;
  }
  bool eval_h(Index, const Number* x, bool, Number obj_factor, Index, const Number* lambda, bool,
              Index nele_hess, Index* i_row, Index* j_col, Number* values) override {
    if (!hessian_) return false;
    if (!values) {
      for (Index k = 0; k < nele_hess; ++k) {
        i_row[k] = nlp_.hess_row[k];
        j_col[k] = nlp_.hess_col[k];
      }
    } else {
      nlp_.Hessian(x, obj_factor, lambda, values);
    }
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number*,
                         const Number*, Index, const Number*, const Number*, Number obj_value,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    result_.x = Eigen::Map<const Eigen::VectorXd>(x, n);
    result_.objective = obj_value;
  }

 private:
  Nlp& nlp_;
  bool hessian_;
  Result& result_;
};

std::string StatusText(Ipopt::ApplicationReturnStatus status) {
  switch (status) {
    case Ipopt::Solve_Succeeded:
      return "solve succeeded";
    case Ipopt::Solved_To_Acceptable_Level:
      return "solved to acceptable level";
    case Ipopt::Infeasible_Problem_Detected:
      return "infeasible problem detected";
    case Ipopt::Search_Direction_Becomes_Too_Small:
      return "search direction becomes too small";
    case Ipopt::Diverging_Iterates:
      return "diverging iterates";
    case Ipopt::User_Requested_Stop:
      return "user requested stop";
    case Ipopt::Feasible_Point_Found:
      return "feasible point found";
    case Ipopt::Maximum_Iterations_Exceeded:
      return "maximum iterations exceeded";
    case Ipopt::Restoration_Failed:
      return "restoration failed";
    case Ipopt::Error_In_Step_Computation:
      return "error in step computation";
    case Ipopt::Maximum_CpuTime_Exceeded:
      return "maximum cpu time exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom:
      return "not enough degrees of freedom";
    case Ipopt::Invalid_Problem_Definition:
      return "invalid problem definition";
    case Ipopt::Invalid_Option:
      return "invalid option";
    case Ipopt::Invalid_Number_Detected:
      return "invalid number detected";
    default:
      return fmt::format("ipopt status {}", static_cast<int>(status));
  }
}

// one application for the process, used only under the mutex (mumps is not reentrant)
std::mutex& IpoptMutex() {
  static std::mutex mutex;
  return mutex;
}

Ipopt::IpoptApplication& Application() {
  static Ipopt::SmartPtr<Ipopt::IpoptApplication> app = [] {
    Ipopt::SmartPtr<Ipopt::IpoptApplication> a = IpoptApplicationFactory();
    a->Options()->SetIntegerValue("print_level", 0);
    a->Options()->SetStringValue("sb", "yes");
    a->Options()->SetStringValue("linear_solver", "mumps");
    if (a->Initialize("") != Ipopt::Solve_Succeeded) {
      throw Error("ipopt::Solve: IpoptApplication::Initialize failed");
    }
    return a;
  }();
  return *app;
}

}  // namespace

double QuadraticProgram::Objective(const double* x) {
  double f = 0;
  for (int i = 0; i < num_variables(); ++i) f += c[i] * x[i];
  for (size_t k = 0; k < hess_val.size(); ++k) {
    const int i = hess_row[k], j = hess_col[k];
    f += (i == j ? 0.5 : 1.0) * hess_val[k] * x[i] * x[j];
  }
  return f;
}

void QuadraticProgram::Gradient(const double* x, double* g) {
  for (int i = 0; i < num_variables(); ++i) g[i] = c[i];
  AddHessianTimes(x, g);
}

void QuadraticProgram::AddHessianTimes(const double* x, double* out) const {
  for (size_t k = 0; k < hess_val.size(); ++k) {
    const int i = hess_row[k], j = hess_col[k];
    out[i] += hess_val[k] * x[j];
    if (i != j) out[j] += hess_val[k] * x[i];
  }
}

void QuadraticProgram::Constraints(const double* x, double* g) {
  for (int r = 0; r < num_constraints(); ++r) g[r] = 0;
  for (size_t k = 0; k < jac_val.size(); ++k) g[jac_row[k]] += jac_val[k] * x[jac_col[k]];
}

void QuadraticProgram::Jacobian(const double*, double* values) {
  std::copy(jac_val.begin(), jac_val.end(), values);
}

void QuadraticProgram::Hessian(const double*, double obj_factor, const double*, double* values) {
  for (size_t k = 0; k < hess_val.size(); ++k) values[k] = obj_factor * hess_val[k];
}

void QuadraticProgram::AddJacobian(int row, int col, double value) {
  jac_row.push_back(row);
  jac_col.push_back(col);
  jac_val.push_back(value);
}

void QuadraticProgram::AddHessian(int row, int col, double value) {
  hess_row.push_back(row);
  hess_col.push_back(col);
  hess_val.push_back(value);
}

Options StepOptions() {
  Options options;
  options.quadratic = true;
  options.tol = 1e-4;
  options.acceptable_tol = 1e-3;
  options.min_refinement_steps = 0;
  options.constr_viol_tol = 1e-7;
  options.max_iter = 100;
  return options;
}

Result Solve(Nlp& nlp, const Options& options) {
  const int n = nlp.num_variables();
  if (nlp.x_upper.size() != n || nlp.x_start.size() != n ||
      nlp.g_upper.size() != nlp.num_constraints() || nlp.jac_row.size() != nlp.jac_col.size() ||
      nlp.hess_row.size() != nlp.hess_col.size()) {
    throw Error("ipopt::Solve: inconsistent problem sizes");
  }
  Result result;
  result.x = nlp.x_start;
  const bool hessian = !options.limited_memory;

  // the lock covers the adapter's whole life: the application keeps a reference to the last
  // tnlp until its next OptimizeTNLP, and Ipopt's reference counts are not atomic, so releasing
  // it outside the lock would race with another thread's solve (found by ThreadSanitizer)
  std::lock_guard<std::mutex> lock(IpoptMutex());
  Ipopt::SmartPtr<Ipopt::TNLP> tnlp = new Adapter(nlp, hessian, result);
  Ipopt::IpoptApplication& app = Application();
  Ipopt::SmartPtr<Ipopt::OptionsList> o = app.Options();
  // every option this adapter varies is set on every call (the application is shared)
  o->SetNumericValue("tol", options.tol);
  o->SetNumericValue("acceptable_tol", options.acceptable_tol);
  o->SetNumericValue("constr_viol_tol", options.constr_viol_tol);
  o->SetIntegerValue("max_iter", options.max_iter);
  o->SetNumericValue("max_cpu_time", options.max_cpu_time);
  const char* yes_no[] = {"no", "yes"};
  o->SetStringValue("hessian_constant", yes_no[options.quadratic]);
  o->SetStringValue("jac_c_constant", yes_no[options.quadratic]);
  o->SetStringValue("jac_d_constant", yes_no[options.quadratic]);
  o->SetStringValue("mehrotra_algorithm", yes_no[options.quadratic]);
  o->SetStringValue("hessian_approximation", hessian ? "exact" : "limited-memory");
  o->SetNumericValue("mu_init", options.mu_init);
  o->SetIntegerValue("min_refinement_steps", options.min_refinement_steps);
  const Ipopt::ApplicationReturnStatus status = app.OptimizeTNLP(tnlp);
  result.status = static_cast<int>(status);
  result.message = StatusText(status);
  result.solved = status == Ipopt::Solve_Succeeded || status == Ipopt::Solved_To_Acceptable_Level;
  if (Ipopt::IsValid(app.Statistics())) result.iterations = app.Statistics()->IterationCount();
  return result;
}

}  // namespace pchekov::ipopt
