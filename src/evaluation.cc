#include "pchekov/evaluation.h"

#include <spdlog/fmt/fmt.h>

#include <tuple>

#include "pchekov/error.h"
#include "pchekov/quadrature.h"

namespace pchekov {

CollisionRate ClopperPearson(int collisions, int runs, double confidence) {
  if (runs < 1 || collisions < 0 || collisions > runs) {
    throw Error(fmt::format(
        "ClopperPearson: need 0 <= collisions <= runs and runs >= 1, got {} of {}", collisions,
        runs));
  }
  if (!(confidence > 0 && confidence < 1)) {
    throw Error(fmt::format("ClopperPearson: confidence {:g} must be in (0, 1)", confidence));
  }
  CollisionRate r;
  std::tie(r.lower, r.upper) = BinomialInterval(collisions, runs, confidence);
  r.collisions = collisions;
  r.runs = runs;
  r.rate = static_cast<double>(collisions) / runs;
  return r;
}

bool SatisfiesChanceConstraint(int collisions, int runs, double chance, double tolerance) {
  return collisions <= tolerance * chance * runs + 1e-9;
}

ExecutionVerdict Evaluate(const ExecutionResult& result, double chance, double tolerance) {
  const int runs = static_cast<int>(result.runs.size());
  if (runs == 0) throw Error("Evaluate: the batch has no runs");
  ExecutionVerdict v;
  v.continuous = ClopperPearson(result.continuous_collisions(), runs);
  v.discrete = ClopperPearson(result.discrete_collisions(), runs);
  v.satisfies_continuous = SatisfiesChanceConstraint(v.continuous.collisions, runs, chance, tolerance);
  v.satisfies_discrete = SatisfiesChanceConstraint(v.discrete.collisions, runs, chance, tolerance);
  return v;
}

}  // namespace pchekov
