#include "pchekov/ik.h"

#include <Eigen/Dense>

namespace pchekov {

std::optional<Eigen::VectorXd> SolveIk(const Robot& robot, mjData* d, const Eigen::Isometry3d& X_WT,
                                       const Eigen::VectorXd& seed, const IkSettings& settings,
                                       const std::vector<bool>& frozen) {
  const int n = robot.dof();
  Eigen::VectorXd q = seed.cwiseMax(robot.lower_limits()).cwiseMin(robot.upper_limits());
  for (int it = 0; it < settings.max_iterations; ++it) {
    const Eigen::Isometry3d X_WE = robot.EndEffectorPose(d, q);
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = X_WT.translation() - X_WE.translation();
    const Eigen::AngleAxisd rot(X_WT.linear() * X_WE.linear().transpose());
    e.tail<3>() = rot.angle() * rot.axis();
    if (e.head<3>().norm() < settings.position_tolerance &&
        e.tail<3>().norm() < settings.angle_tolerance) {
      return q;
    }
    Matrix6Xd J = robot.EndEffectorJacobian(d, q);
    for (int i = 0; i < n; ++i) {
      if (!frozen.empty() && frozen[i]) J.col(i).setZero();
    }
    const double l2 = settings.damping * settings.damping;
    const Eigen::Matrix<double, 6, 6> JJt = J * J.transpose() + l2 * Eigen::Matrix<double, 6, 6>::Identity();
    Eigen::VectorXd dq = J.transpose() * JJt.ldlt().solve(e);
    const double largest = dq.cwiseAbs().maxCoeff();
    if (largest > settings.max_step) dq *= settings.max_step / largest;
    q = (q + dq).cwiseMax(robot.lower_limits()).cwiseMin(robot.upper_limits());
  }
  return std::nullopt;
}

}  // namespace pchekov
