#include "pchekov/quadrature.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "pchekov/error.h"

namespace pchekov {
namespace {

// probabilists' hermite polynomial He_n(x) by its three-term recurrence
double He(int n, double x) {
  double prev = 0, p = 1;
  for (int k = 0; k < n; ++k) {
    const double next = x * p - k * prev;
    prev = p;
    p = next;
  }
  return p;
}

double Factorial(int n) { return n <= 1 ? 1.0 : n * Factorial(n - 1); }

// E[X^k] for X ~ N(0, 1): (k - 1)!! for even k, 0 for odd k
double NormalMoment(int k) {
  if (k % 2) return 0;
  double m = 1;
  for (int i = k - 1; i > 1; i -= 2) m *= i;
  return m;
}

void ExpectRule(int n, const std::vector<double>& nodes, const std::vector<double>& weights) {
  const GaussHermiteRule rule = GaussHermite(n);
  ASSERT_EQ(rule.nodes.size(), nodes.size());
  ASSERT_EQ(rule.weights.size(), weights.size());
  for (size_t i = 0; i < nodes.size(); ++i) {
    EXPECT_NEAR(rule.nodes[i], nodes[i], 1e-14) << "n " << n << " node " << i;
    EXPECT_NEAR(rule.weights[i], weights[i], 1e-14) << "n " << n << " weight " << i;
  }
}

TEST(QuadratureTest, GaussHermiteKnownRules) {
  ExpectRule(1, {0}, {1});
  ExpectRule(2, {-1, 1}, {0.5, 0.5});
  ExpectRule(3, {-std::sqrt(3.0), 0, std::sqrt(3.0)}, {1.0 / 6, 2.0 / 3, 1.0 / 6});
  // He_4 = x^4 - 6 x^2 + 3: x^2 = 3 -+ sqrt(6), weights 1 / (4 (3 +- sqrt(6)))
  const double s6 = std::sqrt(6.0);
  const double a = std::sqrt(3 + s6), b = std::sqrt(3 - s6);
  const double wa = 1 / (4 * (3 + s6)), wb = 1 / (4 * (3 - s6));
  ExpectRule(4, {-a, -b, b, a}, {wa, wb, wb, wa});
  // He_5 = x^5 - 10 x^3 + 15 x: x^2 = 5 -+ sqrt(10); w = n! / (n^2 He_{n-1}(x)^2)
  const double s10 = std::sqrt(10.0);
  const double c = std::sqrt(5 + s10), d = std::sqrt(5 - s10);
  auto w5 = [](double x) { return 120.0 / (25.0 * He(4, x) * He(4, x)); };
  ExpectRule(5, {-c, -d, 0, d, c}, {w5(c), w5(d), 8.0 / 15, w5(d), w5(c)});
  EXPECT_NEAR(w5(d), 0.2220759220056126, 1e-15);
  EXPECT_NEAR(w5(c), 0.01125741132772071, 1e-15);
}

TEST(QuadratureTest, GaussHermiteNodesAreRootsAndWeightsSumToOne) {
  for (int n = 1; n <= 20; ++n) {
    const GaussHermiteRule rule = GaussHermite(n);
    ASSERT_EQ(static_cast<int>(rule.nodes.size()), n);
    double sum = 0;
    for (int i = 0; i < n; ++i) {
      sum += rule.weights[i];
      EXPECT_GT(rule.weights[i], 0) << "n " << n;
      if (i > 0) {
        EXPECT_LT(rule.nodes[i - 1], rule.nodes[i]) << "n " << n;
      }
      // a root of He_n, relative to the size of its terms
      const double x = rule.nodes[i];
      const double size = std::pow(std::abs(x) + 1, n) * Factorial(n) / Factorial(n / 2);
      EXPECT_LT(std::abs(He(n, x)) / size, 1e-13) << "n " << n << " node " << i;
      // the weight formula n! / (n^2 He_{n-1}(x)^2) for the normal measure
      const double w = Factorial(n) / (n * n * He(n - 1, x) * He(n - 1, x));
      EXPECT_NEAR(rule.weights[i] / w, 1, 1e-10) << "n " << n << " node " << i;
    }
    EXPECT_NEAR(sum, 1, 1e-14) << "n " << n;
  }
}

TEST(QuadratureTest, GaussHermiteExactForPolynomialsUpToDegree2nMinus1) {
  for (int n = 1; n <= 20; ++n) {
    const GaussHermiteRule rule = GaussHermite(n);
    for (int k = 0; k <= 2 * n - 1; ++k) {
      double sum = 0;
      for (int i = 0; i < n; ++i) sum += rule.weights[i] * std::pow(rule.nodes[i], k);
      // odd moments cancel against the size of the largest term
      const double scale = std::max(1.0, NormalMoment(k % 2 ? k + 1 : k));
      EXPECT_NEAR(sum, NormalMoment(k), 1e-12 * scale) << "n " << n << " degree " << k;
    }
    // and not beyond: E[X^2n] is missed by the product of the squared nodes
    double sum = 0;
    for (int i = 0; i < n; ++i) sum += rule.weights[i] * std::pow(rule.nodes[i], 2 * n);
    EXPECT_LT(sum, NormalMoment(2 * n) * (1 - 1e-6)) << "n " << n;
  }
}

TEST(QuadratureTest, GaussHermiteRejectsBadNodeCounts) {
  EXPECT_THROW(GaussHermite(0), Error);
  EXPECT_THROW(GaussHermite(21), Error);
  EXPECT_THROW(GaussHermite(-3), Error);
  try {
    GaussHermite(21);
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("21"), std::string::npos) << e.what();
  }
}

TEST(QuadratureTest, InverseNormalCdfInvertsErfc) {
  // known quantiles (checked with mpmath at 50 digits: sqrt(2) erfinv(2p - 1), and the root of
  // log ncdf(x) = log p in the far tails)
  EXPECT_DOUBLE_EQ(InverseNormalCdf(0.5), 0);
  EXPECT_NEAR(InverseNormalCdf(0.975), 1.9599639845400542, 1e-15);
  EXPECT_NEAR(InverseNormalCdf(0.025), -1.9599639845400542, 1e-15);
  EXPECT_NEAR(InverseNormalCdf(0.995), 2.5758293035489008, 1e-15);
  EXPECT_NEAR(InverseNormalCdf(0.8413447460685429), 1.0, 1e-14);
  EXPECT_NEAR(InverseNormalCdf(1e-10), -6.3613409024040562, 1e-14);
  EXPECT_NEAR(InverseNormalCdf(1e-300), -37.047096299361199, 1e-13);
  EXPECT_NEAR(InverseNormalCdf(1 - 0x1p-53), 8.2095361516013869, 1e-13);
  // the smallest subnormal still has a finite quantile
  EXPECT_NEAR(InverseNormalCdf(std::numeric_limits<double>::denorm_min()), -38.467405617144346,
              1e-13);
  EXPECT_EQ(InverseNormalCdf(0), -INFINITY);
  EXPECT_EQ(InverseNormalCdf(1), INFINITY);
  // round trips through the erfc-based cdf over the lower tail (p exact to rounding) and the
  // upper half, where p = 1 - tail carries an absolute rounding error of 1.1e-16
  for (double x = -37; x <= 6; x += 0.0173) {
    const double p = NormalCdf(x);
    const double density = std::exp(-0.5 * x * x) / std::sqrt(2 * M_PI);
    const double tolerance = 1e-13 * std::max(1.0, std::abs(x)) + (x > 0 ? 2.3e-16 / density : 0);
    EXPECT_NEAR(InverseNormalCdf(p), x, tolerance) << "x " << x;
  }
  for (double p : {1e-300, 1e-100, 1e-20, 1e-12, 0.02425, 0.075, 0.3, 0.425}) {
    EXPECT_NEAR(NormalCdf(InverseNormalCdf(p)) / p, 1, 1e-13) << "p " << p;
  }
  for (double p : {0.02425, 0.075, 0.3, 0.425}) {
    EXPECT_NEAR(InverseNormalCdf(1 - p), -InverseNormalCdf(p), 1e-13) << "p " << p;
  }
  EXPECT_THROW(InverseNormalCdf(-0.1), Error);
  EXPECT_THROW(InverseNormalCdf(1.5), Error);
  EXPECT_THROW(InverseNormalCdf(NAN), Error);
}

TEST(QuadratureTest, SobolPointsAreStratifiedShiftedAndSeeded) {
  const int dim = 7, count = 1024;
  const Eigen::MatrixXd u = SobolPoints(dim, count, 5);
  ASSERT_EQ(u.rows(), dim);
  ASSERT_EQ(u.cols(), count);
  EXPECT_GT(u.minCoeff(), 0);
  EXPECT_LT(u.maxCoeff(), 1);
  // a digitally shifted (0, m, 1)-net: each of the 1024 cells of width 1/1024 holds one point
  for (int i = 0; i < dim; ++i) {
    std::vector<int> cells(count, 0);
    // the sequence after the origin: points 1..1024 plus the origin's image make the net, so
    // one cell holds two points and one none at most
    for (int j = 0; j < count; ++j) ++cells[static_cast<int>(u(i, j) * count)];
    int empty = 0;
    for (int c : cells) {
      EXPECT_LE(c, 2);
      empty += c == 0;
    }
    EXPECT_LE(empty, 1) << "dimension " << i;
  }
  EXPECT_EQ(SobolPoints(dim, count, 5), u);
  EXPECT_NE(SobolPoints(dim, count, 6), u);
  // the normal points: mean ~ 0 and variance ~ 1 far better than 1/sqrt(n)
  const Eigen::MatrixXd y = SobolNormalPoints(dim, 4096, 3);
  for (int i = 0; i < dim; ++i) {
    const double mean = y.row(i).mean();
    const double var = y.row(i).squaredNorm() / y.cols() - mean * mean;
    EXPECT_NEAR(mean, 0, 5e-3) << "dimension " << i;
    EXPECT_NEAR(var, 1, 2e-2) << "dimension " << i;
  }
  EXPECT_THROW(SobolPoints(0, 10, 1), Error);
  EXPECT_THROW(SobolPoints(3, -1, 1), Error);
}

TEST(QuadratureTest, RandomNormalPointsHaveNormalMoments) {
  const Eigen::MatrixXd y = RandomNormalPoints(3, 200000, 11);
  for (int i = 0; i < 3; ++i) {
    const double mean = y.row(i).mean();
    const double var = y.row(i).squaredNorm() / y.cols() - mean * mean;
    // 5 standard errors
    EXPECT_NEAR(mean, 0, 5 * std::sqrt(1.0 / y.cols()));
    EXPECT_NEAR(var, 1, 5 * std::sqrt(2.0 / y.cols()));
    double below = 0;
    for (int j = 0; j < y.cols(); ++j) below += y(i, j) < -1.5;
    EXPECT_NEAR(below / y.cols(), NormalCdf(-1.5), 5 * std::sqrt(0.067 * 0.933 / y.cols()));
  }
  EXPECT_EQ(RandomNormalPoints(3, 10, 11), RandomNormalPoints(3, 10, 11));
  EXPECT_THROW(RandomNormalPoints(0, 10, 1), Error);
}

}  // namespace
}  // namespace pchekov
