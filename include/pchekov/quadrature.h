// Integration rules for expectations over a standard normal: Gauss-Hermite quadrature, the
// normal CDF and its inverse, randomized Sobol points for quasi-Monte Carlo, and the
// confidence intervals of sampled estimates.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <utility>
#include <vector>

namespace pchekov {

// An n-point Gauss-Hermite rule in the probabilists' form: E[f(X)] ~= sum_i weights[i] *
// f(nodes[i]) for X ~ N(0, 1), exact when f is a polynomial of degree up to 2n - 1.
struct GaussHermiteRule {
  std::vector<double> nodes;    // (n) ascending, symmetric about 0 (sqrt(2) x the physicists')
  std::vector<double> weights;  // (n) positive, symmetric, summing to 1
};

// The n-point rule by Golub-Welsch: the nodes are the eigenvalues of the symmetric tridiagonal
// Jacobi matrix of the monic Hermite polynomials He_k (zero diagonal, off-diagonal sqrt(k)),
// refined by Newton steps on the orthonormal recurrence; the weights are the Christoffel
// numbers 1 / sum_k p_k(x_i)^2 of the orthonormal polynomials p_k = He_k / sqrt(k!), normalized
// to sum to 1. Throws pchekov::Error for n outside 1..20.
GaussHermiteRule GaussHermite(int n);

// The standard normal CDF Phi(x) = P(X <= x), accurate in both tails (via erfc).
double NormalCdf(double x);

// Phi^-1(p) for p in [0, 1]: -inf at 0, +inf at 1. Boost.Math's normal quantile
// (-sqrt(2) erfc^-1(2p), within a few units in the last place). Throws pchekov::Error for p
// outside [0, 1] or NaN.
double InverseNormalCdf(double p);

// The first `count` points (after the origin) of the `dim`-dimensional Sobol sequence
// (Boost.Random's Joe-Kuo tables, 32 bits), randomized by a digital shift: every coordinate's
// 32-bit integer is XORed with a per-dimension random word drawn from `seed`, which keeps the
// sequence's net structure and makes each point uniform on the unit cube. Coordinates are
// mapped to the centres of their 2^-32 cells, so they lie strictly inside (0, 1).
// (dim x count). Throws pchekov::Error for dim outside 1..1000 or a negative count.
Eigen::MatrixXd SobolPoints(int dim, int count, std::uint64_t seed);

// SobolPoints through InverseNormalCdf: quasi-random standard normal points (dim x count).
Eigen::MatrixXd SobolNormalPoints(int dim, int count, std::uint64_t seed);

// `count` independent standard normal points (dim x count) from a 64-bit Mersenne twister
// seeded with `seed`, by inversion (InverseNormalCdf of 53-bit uniforms), so the draws do not
// depend on the standard library's distributions. Throws pchekov::Error for dim < 1 or a
// negative count.
Eigen::MatrixXd RandomNormalPoints(int dim, int count, std::uint64_t seed);

// The Clopper-Pearson (exact binomial) interval {lower, upper} of `successes` out of `trials`
// at two-sided `confidence`: beta quantiles, lower = 0 at 0 successes, upper = 1 at `trials`.
// Throws pchekov::Error unless 0 <= successes <= trials, trials >= 1, confidence in (0, 1).
std::pair<double, double> BinomialInterval(int successes, int trials, double confidence);

// The p-quantile of Student's t with `dof` degrees of freedom (p in (0, 1), dof > 0; not
// validated).
double StudentTQuantile(double p, double dof);

}  // namespace pchekov
