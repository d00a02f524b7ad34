#include "core/calibration_estimation.h"

#include <Eigen/Dense>
#include <cmath>

namespace pedonav::core {
namespace {

struct BlockStats {
  std::size_t begin = 0;  // index of the first sample
  std::size_t end = 0;    // one past the last sample
  bool still = false;
};

bool is_still(std::span<const Sample> block, double max_std) {
  if (block.size() < 2) return false;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Vector3d sum_sq = Eigen::Vector3d::Zero();
  for (const Sample& sample : block) {
    sum += sample.value;
    sum_sq += sample.value.cwiseAbs2();
  }
  const double n = static_cast<double>(block.size());
  const Eigen::Vector3d mean = sum / n;
  const Eigen::Vector3d variance = (sum_sq / n - mean.cwiseAbs2()).cwiseMax(0.0);
  return (variance.array().sqrt() < max_std).all();
}

}  // namespace

std::vector<StillSegment> find_still_segments(std::span<const Sample> accelerometer,
                                              const StillSegmentSettings& settings) {
  // Blocks of half the minimum duration: a run of still blocks covering the minimum duration is a
  // still segment, so a pause is found wherever it starts.
  const auto block_ns = static_cast<std::int64_t>(settings.min_duration_s * kNsPerS / 2.0);
  std::vector<BlockStats> blocks;
  for (std::size_t begin = 0; begin < accelerometer.size();) {
    std::size_t end = begin + 1;
    while (end < accelerometer.size() &&
           accelerometer[end].t_ns - accelerometer[begin].t_ns < block_ns) {
      ++end;
    }
    blocks.push_back(
        {begin, end,
         is_still(accelerometer.subspan(begin, end - begin), settings.max_accel_std_mps2)});
    begin = end;
  }

  std::vector<StillSegment> segments;
  const auto min_ns = static_cast<std::int64_t>(settings.min_duration_s * kNsPerS);
  for (std::size_t i = 0; i < blocks.size();) {
    if (!blocks[i].still) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j + 1 < blocks.size() && blocks[j + 1].still) ++j;
    const std::size_t first = blocks[i].begin;
    const std::size_t last = blocks[j].end - 1;
    if (accelerometer[last].t_ns - accelerometer[first].t_ns >= min_ns - block_ns / 4) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (std::size_t k = first; k <= last; ++k) sum += accelerometer[k].value;
      const std::size_t count = last - first + 1;
      segments.push_back({accelerometer[first].t_ns, accelerometer[last].t_ns, count,
                          sum / static_cast<double>(count)});
    }
    i = j + 1;
  }
  return segments;
}

std::optional<Eigen::Vector3d> estimate_gyro_bias(std::span<const Sample> gyroscope,
                                                  std::int64_t start_t_ns, std::int64_t end_t_ns) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  std::size_t count = 0;
  for (const Sample& sample : gyroscope) {
    if (sample.t_ns < start_t_ns || sample.t_ns > end_t_ns) continue;
    sum += sample.value;
    ++count;
  }
  if (count == 0) return std::nullopt;
  return sum / static_cast<double>(count);
}

std::optional<AxisCalibration> estimate_accel_calibration(std::span<const Eigen::Vector3d> means,
                                                          double gravity_mps2) {
  constexpr int kMinPositions = 6;
  constexpr int kMaxIterations = 50;
  constexpr double kStepTolerance = 1e-12;
  constexpr double kMaxRmsResidualFraction = 0.01;  // of g, after convergence
  if (means.size() < kMinPositions) return std::nullopt;

  // Axis-aligned guess: along each axis the largest and smallest means are ≈ b ± K·g.
  Eigen::Vector3d max = means[0];
  Eigen::Vector3d min = means[0];
  for (const Eigen::Vector3d& mean : means) {
    max = max.cwiseMax(mean);
    min = min.cwiseMin(mean);
  }
  if (((max - min).array() < gravity_mps2).any()) return std::nullopt;  // an axis never sees ±g
  AxisCalibration estimate;
  estimate.bias = (max + min) / 2.0;
  estimate.scale = (max - min) / (2.0 * gravity_mps2);

  const auto rows = static_cast<Eigen::Index>(means.size());
  Eigen::MatrixXd jacobian(rows, 6);
  Eigen::VectorXd residual(rows);
  for (int iteration = 0; iteration < kMaxIterations; ++iteration) {
    for (Eigen::Index i = 0; i < rows; ++i) {
      const Eigen::Vector3d corrected = apply(estimate, means[static_cast<std::size_t>(i)]);
      const double norm = corrected.norm();
      residual(i) = norm - gravity_mps2;
      // r = |(m − b) ⊘ K| − g; ∂r/∂K_j = −u_j²/(|u| K_j), ∂r/∂b_j = −u_j/(|u| K_j).
      for (Eigen::Index j = 0; j < 3; ++j) {
        jacobian(i, j) = -corrected(j) * corrected(j) / (norm * estimate.scale(j));
        jacobian(i, 3 + j) = -corrected(j) / (norm * estimate.scale(j));
      }
    }
    const Eigen::VectorXd step = jacobian.colPivHouseholderQr().solve(-residual);
    if (!step.allFinite()) return std::nullopt;
    estimate.scale += step.head<3>();
    estimate.bias += step.tail<3>();
    if (step.norm() < kStepTolerance) break;
  }
  double sum_sq = 0.0;
  for (const Eigen::Vector3d& mean : means) {
    sum_sq += std::pow(apply(estimate, mean).norm() - gravity_mps2, 2);
  }
  const double rms = std::sqrt(sum_sq / static_cast<double>(means.size()));
  if (!is_valid(estimate) || rms > kMaxRmsResidualFraction * gravity_mps2) return std::nullopt;
  return estimate;
}

}  // namespace pedonav::core
