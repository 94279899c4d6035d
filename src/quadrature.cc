#include "pchekov/quadrature.h"

#include <Eigen/Eigenvalues>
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

// horner evaluation of c[0] + c[1] r + ... + c[7] r^7
double Poly(const double (&c)[8], double r) {
  double s = c[7];
  for (int i = 6; i >= 0; --i) s = s * r + c[i];
  return s;
}

// Wichura's AS241 (PPND16)
double Ppnd16(double p) {
  static const double a[8] = {3.3871328727963666080e0, 1.3314166789178437745e+2,
                              1.9715909503065514427e+3, 1.3731693765509461125e+4,
                              4.5921953931549871457e+4, 6.7265770927008700853e+4,
                              3.3430575583588128105e+4, 2.5090809287301226727e+3};
  static const double b[8] = {1.0,
                              4.2313330701600911252e+1, 6.8718700749205790830e+2,
                              5.3941960214247511077e+3, 2.1213794301586595867e+4,
                              3.9307895800092710610e+4, 2.8729085735721942674e+4,
                              5.2264952788528545610e+3};
  static const double c[8] = {1.42343711074968357734e0, 4.63033784615654529590e0,
                              5.76949722146069140550e0, 3.64784832476320460504e0,
                              1.27045825245236838258e0, 2.41780725177450611770e-1,
                              2.27238449892691845833e-2, 7.74545014278341407640e-4};
  static const double d[8] = {1.0,
                              2.05319162663775882187e0, 1.67638483018380384940e0,
                              6.89767334985100004550e-1, 1.48103976427480074590e-1,
                              1.51986665636164571966e-2, 5.47593808499534494600e-4,
                              1.05075007164441684324e-9};
  static const double e[8] = {6.65790464350110377720e0, 5.46378491116411436990e0,
                              1.78482653991729133580e0, 2.96560571828504891230e-1,
                              2.65321895265761230930e-2, 1.24266094738807843860e-3,
                              2.71155556874348757815e-5, 2.01033439929228813265e-7};
  static const double f[8] = {1.0,
                              5.99832206555887937690e-1, 1.36929880922735805310e-1,
                              1.48753612908506148525e-2, 7.86869131145613259100e-4,
                              1.84631831751005468180e-5, 1.42151175831644588870e-7,
                              2.04426310338993978564e-15};
  const double q = p - 0.5;
  if (std::abs(q) <= 0.425) {
    const double r = 0.180625 - q * q;
    return q * Poly(a, r) / Poly(b, r);
  }
  double r = q < 0 ? p : 1 - p;
  r = std::sqrt(-std::log(r));
  double x;
  if (r <= 5) {
    r -= 1.6;
    x = Poly(c, r) / Poly(d, r);
  } else {
    r -= 5;
    x = Poly(e, r) / Poly(f, r);
  }
  return q < 0 ? -x : x;
}

std::uint32_t NextWord(std::mt19937_64& rng) { return static_cast<std::uint32_t>(rng() >> 32); }

}  // namespace

GaussHermiteRule GaussHermite(int n) {
  if (n < 1 || n > 20) {
    throw Error("GaussHermite: nodes must be in 1..20, got " + std::to_string(n));
  }
  // jacobi matrix of the monic probabilists' hermite polynomials
  Eigen::MatrixXd jacobi = Eigen::MatrixXd::Zero(n, n);
  for (int k = 1; k < n; ++k) {
    jacobi(k, k - 1) = jacobi(k - 1, k) = std::sqrt(static_cast<double>(k));
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(jacobi);
  if (solver.info() != Eigen::Success) {
    throw Error("GaussHermite: eigen-decomposition failed for n " + std::to_string(n));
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
    throw Error("InverseNormalCdf: p must be in [0, 1], got " + std::to_string(p));
  }
  if (p == 0) return -std::numeric_limits<double>::infinity();
  if (p == 1) return std::numeric_limits<double>::infinity();
  double x = Ppnd16(p);
  // one newton step on the tail beyond x, where erfc is accurate: residual = Phi(x) - p
  const double density = std::exp(-0.5 * x * x) / std::sqrt(2 * M_PI);
  if (density > 0) {
    const double residual = x < 0 ? NormalCdf(x) - p : (1 - p) - NormalCdf(-x);
    x -= residual / density;
  }
  return x;
}

Eigen::MatrixXd SobolPoints(int dim, int count, std::uint64_t seed) {
  if (dim < 1 || dim > 1000) {
    throw Error("SobolPoints: dim must be in 1..1000, got " + std::to_string(dim));
  }
  if (count < 0) throw Error("SobolPoints: count must be >= 0, got " + std::to_string(count));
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
  if (dim < 1) throw Error("RandomNormalPoints: dim must be >= 1, got " + std::to_string(dim));
  if (count < 0) {
    throw Error("RandomNormalPoints: count must be >= 0, got " + std::to_string(count));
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

}  // namespace pchekov
