#include "pchekov/noise.h"

#include <spdlog/fmt/fmt.h>

#include <cmath>
#include <string>

#include "pchekov/error.h"

namespace pchekov {
namespace {

// throws unless `v` has `dof` finite entries >= 0
void CheckStdVector(const Eigen::VectorXd& v, const std::string& field, int dof,
                    const std::string& caller) {
  if (v.size() != dof) {
    throw Error(
        fmt::format("{}: noise field {} has {} values, expected {}", caller, field, v.size(), dof));
  }
  for (int i = 0; i < dof; ++i) {
    if (!std::isfinite(v[i]) || v[i] < 0) {
      throw Error(fmt::format("{}: noise field {}[{}] = {:g} must be finite and >= 0", caller,
                              field, i, v[i]));
    }
  }
}

}  // namespace

NoiseModel NoiseModel::Default(int dof) {
  if (dof <= 0) throw Error(fmt::format("NoiseModel::Default: dof = {} must be > 0", dof));
  NoiseModel noise;
  // calibrated (docs/algorithms.md, Noise model): 1.25 x the first guess of 0.01 rad, 0.01 rad/s,
  // 5e-4 rad^2/s^3, 0.01 m, 0.05 rad, 0.02 rad, so that deterministic Chekov plans collide in
  // 20-45% of noisy executions
  noise.initial_position_std = Eigen::VectorXd::Constant(dof, 0.0125);
  noise.initial_velocity_std = Eigen::VectorXd::Constant(dof, 0.0125);
  noise.acceleration_psd = Eigen::VectorXd::Constant(dof, 7.8125e-4);
  noise.camera_position_std = 0.0125;
  noise.camera_orientation_std = 0.0625;
  noise.encoder_std = 0.025;
  return noise;
}

NoiseModel NoiseModel::Scaled(double factor) const {
  if (!(factor > 0) || !std::isfinite(factor)) {
    throw Error(fmt::format("NoiseModel::Scaled: the factor must be positive and finite, got {:g}",
                            factor));
  }
  NoiseModel scaled = *this;
  scaled.initial_position_std *= factor;
  scaled.initial_velocity_std *= factor;
  scaled.acceleration_psd *= factor * factor;
  scaled.camera_position_std *= factor;
  scaled.camera_orientation_std *= factor;
  scaled.encoder_std *= factor;
  return scaled;
}

void NoiseModel::Validate(int dof, const std::string& caller, bool allow_zero_camera) const {
  if (dof <= 0) throw Error(fmt::format("{}: dof = {} must be > 0", caller, dof));
  CheckStdVector(initial_position_std, "initial_position_std", dof, caller);
  CheckStdVector(initial_velocity_std, "initial_velocity_std", dof, caller);
  CheckStdVector(acceleration_psd, "acceleration_psd", dof, caller);
  const char* camera_rule = allow_zero_camera ? " must be finite and >= 0" : " must be finite and > 0";
  const auto camera_ok = [&](double v) {
    return std::isfinite(v) && (allow_zero_camera ? v >= 0 : v > 0);
  };
  if (!camera_ok(camera_position_std)) {
    throw Error(fmt::format("{}: noise field camera_position_std = {:g} m{}", caller,
                            camera_position_std, camera_rule));
  }
  if (!camera_ok(camera_orientation_std)) {
    throw Error(fmt::format("{}: noise field camera_orientation_std = {:g} rad{}", caller,
                            camera_orientation_std, camera_rule));
  }
  if (!std::isfinite(encoder_std) || encoder_std < 0) {
    throw Error(fmt::format("{}: noise field encoder_std = {:g} rad must be finite and >= 0",
                            caller, encoder_std));
  }
}

}  // namespace pchekov
