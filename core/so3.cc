#include "core/so3.h"

#include <cmath>

namespace pedonav::core {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

Eigen::Matrix3d exp_so3(const Eigen::Vector3d& phi_rad) {
  constexpr double kSeriesBelow = 1e-2;
  const double sigma_sq = phi_rad.squaredNorm();
  double sin_over_sigma = 0.0;
  double one_minus_cos_over_sigma_sq = 0.0;
  if (sigma_sq < kSeriesBelow * kSeriesBelow) {
    // Next terms are σ⁶/5040 and σ⁶/40320: below 1e-16 here.
    sin_over_sigma = 1.0 - sigma_sq / 6.0 + sigma_sq * sigma_sq / 120.0;
    one_minus_cos_over_sigma_sq = 0.5 - sigma_sq / 24.0 + sigma_sq * sigma_sq / 720.0;
  } else {
    const double sigma = std::sqrt(sigma_sq);
    sin_over_sigma = std::sin(sigma) / sigma;
    one_minus_cos_over_sigma_sq = (1.0 - std::cos(sigma)) / sigma_sq;
  }
  const Eigen::Matrix3d b = skew(phi_rad);
  return Eigen::Matrix3d::Identity() + sin_over_sigma * b + one_minus_cos_over_sigma_sq * (b * b);
}

Eigen::Matrix3d orthonormalize(const Eigen::Matrix3d& m) {
  // One Björck step towards the polar factor: R ← R·(3I − RᵀR)/2. The orthogonality error
  // ε becomes O(ε²), so one step per update keeps a rotation exact to rounding.
  const Eigen::Matrix3d gram = m.transpose() * m;
  return m * (1.5 * Eigen::Matrix3d::Identity() - 0.5 * gram);
}

double orthonormality_error(const Eigen::Matrix3d& m) {
  return (m.transpose() * m - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
}

}  // namespace pedonav::core
