// Evaluation: what a batch of executions says about a plan. Collision rates with their
// Clopper-Pearson intervals, and the paper's rule for whether a plan satisfied its chance
// constraint.
#pragma once

#include "pchekov/executor.h"

namespace pchekov {

// A collision rate with its Clopper-Pearson interval.
struct CollisionRate {
  int collisions = 0;
  int runs = 0;
  double rate = 0;   // collisions / runs
  double lower = 0;  // interval at the confidence asked for (95% unless said otherwise)
  double upper = 0;
};

// Clopper-Pearson (exact binomial) interval of `collisions` out of `runs` at `confidence`
// (0.95: 2.5% in each tail; lower = 0 when collisions = 0, upper = 1 when collisions = runs).
// Throws pchekov::Error unless 0 <= collisions <= runs, runs >= 1, confidence in (0, 1).
CollisionRate ClopperPearson(int collisions, int runs, double confidence = 0.95);

// The paper's tolerance (Dai et al. 2019, Table I): a plan satisfies its chance constraint
// Delta when its measured collision rate is at most 1.5 Delta.
inline constexpr double kPaperTolerance = 1.5;

// The paper's rule on counts: collisions <= tolerance chance runs (so that 15 of 100 runs pass
// for Delta = 0.1 whatever the rounding).
bool SatisfiesChanceConstraint(int collisions, int runs, double chance,
                               double tolerance = kPaperTolerance);

// The rates of a batch and the rule's verdict on them.
struct ExecutionVerdict {
  CollisionRate continuous;  // a contact at any physics step
  CollisionRate discrete;    // a contact at a waypoint
  bool satisfies_continuous = false;
  bool satisfies_discrete = false;
};

// Throws pchekov::Error for a batch without runs.
ExecutionVerdict Evaluate(const ExecutionResult& result, double chance,
                          double tolerance = kPaperTolerance);

}  // namespace pchekov
