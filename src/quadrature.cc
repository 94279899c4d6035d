#include "pchekov/quadrature.h"

#include <spdlog/fmt/fmt.h>

#include <Eigen/Eigenvalues>
#include <boost/math/distributions/normal.hpp>
#include <boost/math/distributions/students_t.hpp>
#include <boost/math/special_functions/beta.hpp>
#include <boost/random/sobol.hpp>
#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "pchekov/error.h"

namespace pchekov {
namespace {

// orthonormal Hermite polynomials p_k = He_k / sqrt(k!) at x: p_{n-1}, p_n and sum of p_k^2
// over k < n
struct Orthonormal {
  double p_prev = 0, p = 0, sum_squares = 0;
};

Orthonormal Evaluate(int n, double x) {
  Orthonormal r;
  double p_prev = 0, p = 1;  // p_{-1}, p_0
  double sum = 0;
  for (int k = 0; k < n; ++k) {
    sum += p * p;
    // x p_k = sqrt(k + 1) p_{k+1} + sqrt(k) p_{k-1}
    const double next = (x * p - std::sqrt(static_cast<double>(k)) * p_prev) /
                        std::sqrt(static_cast<double>(k + 1));
    p_prev = p;
    p = next;
  }
  r.p_prev = p_prev;
  r.p = p;
  r.sum_squares = sum;
  return r;
}

// Boost.Math reports bad arguments, poles, overflows and failed iterations through errno and
// the value it returns instead of throwing: callers check the arguments before and the result
// after, and report with pchekov::Error
namespace policies = boost::math::policies;
using NoThrow = policies::policy<policies::domain_error<policies::errno_on_error>,
                                 policies::pole_error<policies::errno_on_error>,
                                 policies::overflow_error<policies::errno_on_error>,
                                 policies::evaluation_error<policies::errno_on_error>,
                                 policies::rounding_error<policies::errno_on_error>>;

std::uint32_t NextWord(std::mt19937_64& rng) { return static_cast<std::uint32_t>(rng() >> 32); }

}  // namespace

GaussHermiteRule GaussHermite(int n) {
  if (n < 1 || n > 20) {
    throw Error(fmt::format("GaussHermite: nodes must be in 1..20, got {}", n));
  }
  // jacobi matrix of the monic probabilists' hermite polynomials
  Eigen::MatrixXd jacobi = Eigen::MatrixXd::Zero(n, n);
  for (int k = 1; k < n; ++k) {
    jacobi(k, k - 1) = jacobi(k - 1, k) = std::sqrt(static_cast<double>(k));
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(jacobi);
  if (solver.info() != Eigen::Success) {
    throw Error(fmt::format("GaussHermite: eigen-decomposition failed for n {}", n));
  }
  GaussHermiteRule rule;
  rule.nodes.resize(n);
  rule.weights.resize(n);
  for (int i = 0; i < n; ++i) {
    double x = solver.eigenvalues()[i];
    // newton steps on p_n, with p_n' = sqrt(n) p_{n-1}
    for (int step = 0; step < 2; ++step) {
      const Orthonormal o = Evaluate(n, x);
      if (o.p_prev != 0) x -= o.p / (std::sqrt(static_cast<double>(n)) * o.p_prev);
    }
    rule.nodes[i] = x;
  }
  // exact symmetry: x_i = -x_{n-1-i}, and 0 in the middle for odd n
  for (int i = 0; i < n / 2; ++i) {
    const double x = 0.5 * (rule.nodes[n - 1 - i] - rule.nodes[i]);
    rule.nodes[i] = -x;
    rule.nodes[n - 1 - i] = x;
  }
  if (n % 2) rule.nodes[n / 2] = 0;
  // christoffel numbers, normalized (the correction is at rounding level)
  double total = 0;
  for (int i = 0; i < n; ++i) {
    rule.weights[i] = 1 / Evaluate(n, rule.nodes[i]).sum_squares;
    total += rule.weights[i];
  }
  for (int i = 0; i < n; ++i) rule.weights[i] /= total;
  for (int i = 0; i < n / 2; ++i) {
    const double w = 0.5 * (rule.weights[i] + rule.weights[n - 1 - i]);
    rule.weights[i] = rule.weights[n - 1 - i] = w;
  }
  return rule;
}

double NormalCdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

double InverseNormalCdf(double p) {
  if (!(p >= 0 && p <= 1)) {
    throw Error(fmt::format("InverseNormalCdf: p must be in [0, 1], got {:g}", p));
  }
  if (p == 0) return -std::numeric_limits<double>::infinity();
  if (p == 1) return std::numeric_limits<double>::infinity();
  const double x = boost::math::quantile(boost::math::normal_distribution<double, NoThrow>(), p);
  if (!std::isfinite(x)) {
    throw Error(fmt::format("InverseNormalCdf: no finite quantile for p = {:g}", p));
  }
  return x;
}

Eigen::MatrixXd SobolPoints(int dim, int count, std::uint64_t seed) {
  if (dim < 1 || dim > 1000) {
    throw Error(fmt::format("SobolPoints: dim must be in 1..1000, got {}", dim));
  }
  if (count < 0) throw Error(fmt::format("SobolPoints: count must be >= 0, got {}", count));
  std::mt19937_64 rng(seed);
  std::vector<std::uint32_t> shift(dim);
  for (int i = 0; i < dim; ++i) shift[i] = NextWord(rng);
  boost::random::sobol_engine<std::uint32_t, 32> sobol(dim);
  Eigen::MatrixXd u(dim, count);
  const double cell = std::ldexp(1.0, -32);
  for (int j = 0; j < count; ++j) {
    for (int i = 0; i < dim; ++i) {
      const std::uint32_t word = sobol() ^ shift[i];
      u(i, j) = (static_cast<double>(word) + 0.5) * cell;
    }
  }
  return u;
}

Eigen::MatrixXd SobolNormalPoints(int dim, int count, std::uint64_t seed) {
  Eigen::MatrixXd y = SobolPoints(dim, count, seed);
  for (Eigen::Index k = 0; k < y.size(); ++k) y.data()[k] = InverseNormalCdf(y.data()[k]);
  return y;
}

Eigen::MatrixXd RandomNormalPoints(int dim, int count, std::uint64_t seed) {
  if (dim < 1) throw Error(fmt::format("RandomNormalPoints: dim must be >= 1, got {}", dim));
  if (count < 0) {
    throw Error(fmt::format("RandomNormalPoints: count must be >= 0, got {}", count));
  }
  std::mt19937_64 rng(seed);
  const double cell = std::ldexp(1.0, -53);
  Eigen::MatrixXd y(dim, count);
  for (int j = 0; j < count; ++j) {
    for (int i = 0; i < dim; ++i) {
      y(i, j) = InverseNormalCdf((static_cast<double>(rng() >> 11) + 0.5) * cell);
    }
  }
  return y;
}

std::pair<double, double> BinomialInterval(int successes, int trials, double confidence) {
  if (trials < 1 || successes < 0 || successes > trials) {
    throw Error(
        fmt::format("BinomialInterval: need 0 <= successes <= trials and trials >= 1, got {} of {}",
                    successes, trials));
  }
  if (!(confidence > 0 && confidence < 1)) {
    throw Error(fmt::format("BinomialInterval: confidence {:g} must be in (0, 1)", confidence));
  }
  const double tail = 0.5 * (1 - confidence);
  // beta quantiles: lower = B(tail; x, n - x + 1), upper = B(1 - tail; x + 1, n - x)
  const double lower =
      successes == 0 ? 0.0 : boost::math::ibeta_inv(successes, trials - successes + 1, tail);
  const double upper = successes == trials
                           ? 1.0
                           : boost::math::ibeta_inv(successes + 1, trials - successes, 1 - tail);
  return {lower, upper};
}

double StudentTQuantile(double p, double dof) {
  return boost::math::quantile(boost::math::students_t_distribution<double, NoThrow>(dof), p);
}

}  // namespace pchekov
