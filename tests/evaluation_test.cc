#include "pchekov/evaluation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <utility>
#include <vector>

#include "pchekov/error.h"

namespace pchekov {
namespace {

// P(X <= k) for X ~ Binomial(n, p), summed directly
double BinomialCdf(int k, int n, double p) {
  double sum = 0;
  for (int i = 0; i <= k; ++i) {
    sum += std::exp(std::lgamma(n + 1.0) - std::lgamma(i + 1.0) - std::lgamma(n - i + 1.0) +
                    i * std::log(p) + (n - i) * std::log1p(-p));
  }
  return sum;
}

TEST(Evaluation, ClopperPearsonMatchesBinomialTails) {
  // closed forms at the ends: (0 of n) upper = 1 - 0.025^(1/n), (n of n) lower = 0.025^(1/n)
  const CollisionRate none = ClopperPearson(0, 100);
  EXPECT_EQ(none.lower, 0);
  EXPECT_NEAR(none.upper, 1 - std::pow(0.025, 0.01), 1e-12);
  const CollisionRate all = ClopperPearson(100, 100);
  EXPECT_EQ(all.upper, 1);
  EXPECT_NEAR(all.lower, std::pow(0.025, 0.01), 1e-12);
  // inside: the bounds are where the binomial tails equal 2.5%
  for (const auto& [k, n] :
       std::vector<std::pair<int, int>>{{1, 100}, {15, 100}, {27, 100}, {5, 20}}) {
    const CollisionRate r = ClopperPearson(k, n);
    EXPECT_DOUBLE_EQ(r.rate, static_cast<double>(k) / n);
    EXPECT_LT(r.lower, r.rate);
    EXPECT_GT(r.upper, r.rate);
    EXPECT_NEAR(1 - BinomialCdf(k - 1, n, r.lower), 0.025, 1e-9) << k << "/" << n;
    EXPECT_NEAR(BinomialCdf(k, n, r.upper), 0.025, 1e-9) << k << "/" << n;
  }
  EXPECT_THROW(ClopperPearson(0, 0), Error);
  EXPECT_THROW(ClopperPearson(3, 2), Error);
  EXPECT_THROW(ClopperPearson(-1, 2), Error);
  EXPECT_THROW(ClopperPearson(1, 2, 1.0), Error);
}

TEST(Evaluation, ThePapersRuleAllowsHalfAgainTheChanceOnCounts) {
  // 1.5 x 0.1 x 100 = 15 whatever its floating-point rounding (15.000000000000002)
  EXPECT_TRUE(SatisfiesChanceConstraint(15, 100, 0.1));
  EXPECT_FALSE(SatisfiesChanceConstraint(16, 100, 0.1));
  EXPECT_TRUE(SatisfiesChanceConstraint(0, 100, 0.01));
  EXPECT_FALSE(SatisfiesChanceConstraint(2, 100, 0.01));  // 1.5 allowed
  EXPECT_TRUE(SatisfiesChanceConstraint(10, 100, 0.1, 1.0));
  EXPECT_FALSE(SatisfiesChanceConstraint(11, 100, 0.1, 1.0));
}

TEST(Evaluation, EvaluateCountsContinuousAndDiscreteCollisionsApart) {
  ExecutionResult batch;
  batch.runs.resize(20);
  for (int i = 0; i < 4; ++i) batch.runs[i].collided = true;  // 4 in continuous time
  batch.runs[0].collided_discrete = true;                      // 1 of them at a waypoint
  const ExecutionVerdict v = Evaluate(batch, 0.1);
  EXPECT_EQ(v.continuous.collisions, 4);
  EXPECT_EQ(v.continuous.runs, 20);
  EXPECT_DOUBLE_EQ(v.continuous.rate, 0.2);
  EXPECT_EQ(v.discrete.collisions, 1);
  EXPECT_FALSE(v.satisfies_continuous);  // 4 > 1.5 x 0.1 x 20 = 3
  EXPECT_TRUE(v.satisfies_discrete);
  const CollisionRate reference = ClopperPearson(4, 20);
  EXPECT_EQ(v.continuous.lower, reference.lower);
  EXPECT_EQ(v.continuous.upper, reference.upper);
  EXPECT_THROW(Evaluate(ExecutionResult{}, 0.1), Error);
}

}  // namespace
}  // namespace pchekov
