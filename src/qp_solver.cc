#include "qp_solver.h"

#include <spdlog/fmt/fmt.h>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "pchekov/error.h"

namespace pchekov::qp {
namespace {

using SparseRow = std::vector<std::pair<int, double>>;  // (column, coefficient)

// every bound as an inequality a_k^T x >= b_k; a_k is entries [start[k], start[k + 1])
struct Inequalities {
  std::vector<int> start{0};
  std::vector<int> col;
  std::vector<double> val;
  std::vector<double> b;

  int size() const { return static_cast<int>(b.size()); }
  void Add(const SparseRow& row, double sign, double bound) {
    for (const auto& [c, v] : row) {
      col.push_back(c);
      val.push_back(sign * v);
    }
    start.push_back(static_cast<int>(col.size()));
    b.push_back(sign * bound);
  }
  Eigen::VectorXd Times(const Eigen::VectorXd& x) const {
    Eigen::VectorXd out(size());
    for (int k = 0; k < size(); ++k) {
      double sum = 0;
      for (int e = start[k]; e < start[k + 1]; ++e) sum += val[e] * x[col[e]];
      out[k] = sum;
    }
    return out;
  }
  Eigen::VectorXd TransposeTimes(const Eigen::VectorXd& v, int n) const {
    Eigen::VectorXd out = Eigen::VectorXd::Zero(n);
    for (int k = 0; k < size(); ++k) {
      for (int e = start[k]; e < start[k + 1]; ++e) out[col[e]] += val[e] * v[k];
    }
    return out;
  }
};

// H + delta I + A^T diag(d) A (lower triangle), its pattern analysed once and refactored with
// new weights d on every iteration
class NormalMatrix {
 public:
  NormalMatrix(const ipopt::QuadraticProgram& qp, const Inequalities& a) : qp_(qp), a_(a) {
    const int n = qp.num_variables();
    std::vector<Eigen::Triplet<double>> pattern;
    for (int i = 0; i < n; ++i) pattern.emplace_back(i, i, 0.0);
    for (size_t k = 0; k < qp.hess_row.size(); ++k) {
      pattern.emplace_back(qp.hess_row[k], qp.hess_col[k], 0.0);
    }
    ForEachProductEntry(
        [&](int row, int col, int, int, int) { pattern.emplace_back(row, col, 0.0); });
    matrix_.resize(n, n);
    matrix_.setFromTriplets(pattern.begin(), pattern.end());
    matrix_.makeCompressed();
    for (int i = 0; i < n; ++i) diagonal_.push_back(Position(i, i));
    for (size_t k = 0; k < qp.hess_row.size(); ++k) {
      hessian_.push_back(Position(qp.hess_row[k], qp.hess_col[k]));
    }
    ForEachProductEntry(
        [&](int row, int col, int, int, int) { product_.push_back(Position(row, col)); });
    llt_.analyzePattern(matrix_);
  }

  bool Factor(const Eigen::VectorXd& d, double delta) {
    double* v = matrix_.valuePtr();
    std::fill(v, v + matrix_.nonZeros(), 0.0);
    for (int p : diagonal_) v[p] = delta;
    for (size_t k = 0; k < hessian_.size(); ++k) v[hessian_[k]] += qp_.hess_val[k];
    size_t next = 0;
    ForEachProductEntry([&](int, int, int k, int e1, int e2) {
      v[product_[next++]] += d[k] * a_.val[e1] * a_.val[e2];
    });
    llt_.factorize(matrix_);
    return llt_.info() == Eigen::Success;
  }

  Eigen::VectorXd Solve(const Eigen::VectorXd& rhs) const { return llt_.solve(rhs); }

 private:
  // calls f(row, col, k, e1, e2) for each lower-triangle entry (row, col) of a_k a_k^T, the
  // product of a_k's entries e1 and e2 (positions in a_.col / a_.val)
  template <typename F>
  void ForEachProductEntry(F f) const {
    for (int k = 0; k < a_.size(); ++k) {
      for (int e1 = a_.start[k]; e1 < a_.start[k + 1]; ++e1) {
        for (int e2 = a_.start[k]; e2 <= e1; ++e2) {
          const int c1 = a_.col[e1], c2 = a_.col[e2];
          f(std::max(c1, c2), std::min(c1, c2), k, e1, e2);
        }
      }
    }
  }
  int Position(int row, int col) const {
    const int* inner = matrix_.innerIndexPtr();
    const int* begin = inner + matrix_.outerIndexPtr()[col];
    const int* end = inner + matrix_.outerIndexPtr()[col + 1];
    return static_cast<int>(std::lower_bound(begin, end, row) - inner);
  }

  const ipopt::QuadraticProgram& qp_;
  const Inequalities& a_;
  Eigen::SparseMatrix<double> matrix_;
  std::vector<int> diagonal_, hessian_, product_;  // value positions
  Eigen::SimplicialLLT<Eigen::SparseMatrix<double>, Eigen::Lower> llt_;
};

// largest step that keeps v + step dv >= 0 (infinity when dv >= 0)
double StepToBoundary(const Eigen::VectorXd& v, const Eigen::VectorXd& dv) {
  double step = std::numeric_limits<double>::infinity();
  for (int k = 0; k < v.size(); ++k) {
    if (dv[k] < 0) step = std::min(step, -v[k] / dv[k]);
  }
  return step;
}

void CheckSizes(const ipopt::QuadraticProgram& qp) {
  const int n = qp.num_variables(), m = qp.num_constraints();
  if (qp.x_upper.size() != n || qp.x_start.size() != n || qp.c.size() != n ||
      qp.g_upper.size() != m || qp.jac_row.size() != qp.jac_col.size() ||
      qp.jac_row.size() != qp.jac_val.size() || qp.hess_row.size() != qp.hess_col.size() ||
      qp.hess_row.size() != qp.hess_val.size()) {
    throw Error("qp::Solve: inconsistent problem sizes");
  }
  for (size_t k = 0; k < qp.jac_row.size(); ++k) {
    if (qp.jac_row[k] < 0 || qp.jac_row[k] >= m || qp.jac_col[k] < 0 || qp.jac_col[k] >= n) {
      throw Error(fmt::format("qp::Solve: row entry {} is outside the problem", k));
    }
  }
  for (size_t k = 0; k < qp.hess_row.size(); ++k) {
    if (qp.hess_col[k] < 0 || qp.hess_col[k] > qp.hess_row[k] || qp.hess_row[k] >= n) {
      throw Error(fmt::format("qp::Solve: hessian entry {} is not in the lower triangle", k));
    }
  }
}

}  // namespace

ipopt::Result Solve(const ipopt::QuadraticProgram& qp, const Options& options) {
  CheckSizes(qp);
  const int n = qp.num_variables();
  std::vector<SparseRow> rows(qp.num_constraints());
  for (size_t k = 0; k < qp.jac_row.size(); ++k) {
    rows[qp.jac_row[k]].emplace_back(qp.jac_col[k], qp.jac_val[k]);
  }
  Inequalities a;
  for (int i = 0; i < n; ++i) {
    if (std::isfinite(qp.x_lower[i])) a.Add({{i, 1.0}}, 1, qp.x_lower[i]);
    if (std::isfinite(qp.x_upper[i])) a.Add({{i, 1.0}}, -1, qp.x_upper[i]);
  }
  for (int r = 0; r < qp.num_constraints(); ++r) {
    if (std::isfinite(qp.g_lower[r])) a.Add(rows[r], 1, qp.g_lower[r]);
    if (std::isfinite(qp.g_upper[r])) a.Add(rows[r], -1, qp.g_upper[r]);
  }
  const int m = a.size();
  const Eigen::Map<const Eigen::VectorXd> b(a.b.data(), m);
  auto hessian_times = [&](const Eigen::VectorXd& x) {
    Eigen::VectorXd out = Eigen::VectorXd::Zero(n);
    qp.AddHessianTimes(x.data(), out.data());
    return out;
  };
  const double b_scale = 1 + (m ? b.cwiseAbs().maxCoeff() : 0.0);
  const double c_scale = 1 + (n ? qp.c.cwiseAbs().maxCoeff() : 0.0);

  NormalMatrix normal(qp, a);
  ipopt::Result result;
  Eigen::VectorXd x = qp.x_start;
  // start from the slacks of x_start, kept off zero, with complementarity products of 1e-2
  Eigen::VectorXd w = (a.Times(x) - b).cwiseMax(1e-2);
  Eigen::VectorXd z = (1e-2 * w.cwiseInverse()).eval();
  for (int iteration = 0;; ++iteration) {
    const Eigen::VectorXd hx = hessian_times(x);
    const Eigen::VectorXd rp = a.Times(x) - w - b;
    const Eigen::VectorXd rd = hx + qp.c - a.TransposeTimes(z, n);
    const double mu = m ? w.dot(z) / m : 0.0;
    const double objective = 0.5 * x.dot(hx) + qp.c.dot(x);
    const double tol = options.tolerance;
    if ((m == 0 || rp.cwiseAbs().maxCoeff() <= tol * b_scale) &&
        rd.cwiseAbs().maxCoeff() <= tol * c_scale && mu <= tol * (1 + std::abs(objective))) {
      result.solved = true;
      result.message = "optimal";
      result.x = x;
      result.objective = objective;
      result.iterations = iteration;
      return result;
    }
    if (iteration >= options.max_iterations) {
      result.message = fmt::format("iteration limit {} reached", options.max_iterations);
      break;
    }
    const Eigen::VectorXd d = z.cwiseQuotient(w);
    bool factored = false;
    for (double delta : {1e-12, 1e-9, 1e-6}) {
      if ((factored = normal.Factor(d, delta))) break;
    }
    if (!factored) {
      result.message = "the normal equations are not positive definite";
      break;
    }
    // the Newton direction with complementarity residual rc (w o z for the predictor; for the
    // corrector also its second-order term dw o dz, less the centring target sigma mu)
    Eigen::VectorXd dx, dw, dz;
    auto direction = [&](const Eigen::VectorXd& rc) {
      const Eigen::VectorXd u = rc.cwiseQuotient(w) + d.cwiseProduct(rp);
      dx = normal.Solve(-rd - a.TransposeTimes(u, n));
      dw = a.Times(dx) + rp;
      dz = -(rc + z.cwiseProduct(dw)).cwiseQuotient(w);
    };
    // predictor (affine scaling), then the corrector centred at sigma mu
    const Eigen::VectorXd wz = w.cwiseProduct(z);
    direction(wz);
    const double affine = std::min({1.0, StepToBoundary(w, dw), StepToBoundary(z, dz)});
    const double mu_affine = m ? (w + affine * dw).dot(z + affine * dz) / m : 0.0;
    const double sigma = mu > 0 ? std::pow(mu_affine / mu, 3) : 0.0;
    const Eigen::VectorXd correction = dw.cwiseProduct(dz);
    direction((wz + correction).array() - sigma * mu);
    const double step =
        std::min(1.0, 0.995 * std::min(StepToBoundary(w, dw), StepToBoundary(z, dz)));
    x += step * dx;
    w += step * dw;
    z += step * dz;
    result.iterations = iteration + 1;
  }
  result.x = x;
  result.objective = 0.5 * x.dot(hessian_times(x)) + qp.c.dot(x);
  return result;
}

}  // namespace pchekov::qp
