// A random correlated covariance for the risk tests.
#pragma once

#include <Eigen/Core>
#include <random>

namespace pchekov::test {

// a (dof x dof) covariance with joint standard deviations around `scale`, the same for a seed
inline Eigen::MatrixXd RandomCovariance(double scale, unsigned seed, int dof = 7) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd a(dof, dof);
  for (int i = 0; i < dof * dof; ++i) a.data()[i] = normal(rng);
  return scale * scale * (a * a.transpose() / dof + 0.2 * Eigen::MatrixXd::Identity(dof, dof));
}

}  // namespace pchekov::test
