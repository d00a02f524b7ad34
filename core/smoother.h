#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "core/ring_queue.h"

namespace pedonav::core {

// Window of a causal moving average: a number of samples (the paper's 11) or, when window_s > 0,
// a duration, so that 50 Hz and 500 Hz recordings are smoothed alike.
struct SmootherSettings {
  int window_samples = 11;  // used when window_s <= 0
  double window_s = 0.0;    // duration of the window in seconds; > 0 overrides window_samples
};

// Causal moving average of a 3-axis signal. The output lags the input by half the window. Until the
// window has filled, the output is the mean of what has arrived (state().full says when it is the
// full window). A running sum keeps the cost constant per sample; it is recomputed from the window
// every few thousand samples so rounding cannot accumulate.
class Smoother {
 public:
  struct State {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    std::size_t window_count = 0;  // samples currently averaged
    bool full = false;             // the window has filled once
  };

  explicit Smoother(const SmootherSettings& settings = {});

  // Adds a sample (t_ns non-decreasing) and returns the new mean.
  const Eigen::Vector3d& update(std::int64_t t_ns, const Eigen::Vector3d& value);
  void reset();
  const State& state() const { return state_; }

 private:
  struct Entry {
    std::int64_t t_ns = 0;
    Eigen::Vector3d value = Eigen::Vector3d::Zero();
  };

  SmootherSettings settings_;
  std::int64_t window_ns_ = 0;
  RingQueue<Entry> window_;
  Eigen::Vector3d sum_ = Eigen::Vector3d::Zero();
  std::int64_t first_t_ns_ = 0;
  std::size_t updates_since_resum_ = 0;
  State state_;
};

}  // namespace pedonav::core
