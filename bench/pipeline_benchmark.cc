// Full pipeline throughput (calibration, merge, smoothing, attitude, INS, steps, positioning) in
// samples per second on one core. Run: build/release/bench/pipeline_benchmark
#include <benchmark/benchmark.h>

#include <algorithm>
#include <iterator>

#include "core/pipeline.h"
#include "core/simulator.h"

namespace {

using pedonav::core::Sample;

std::vector<Sample> simulated_samples(double accel_rate_hz, double gyro_rate_hz, double walk_s) {
  pedonav::core::WalkScenario scenario = pedonav::core::corridor_scenario();
  scenario.accel_rate_hz = accel_rate_hz;
  scenario.gyro_rate_hz = gyro_rate_hz;
  scenario.walk_s = walk_s;
  scenario.steps = static_cast<int>(walk_s * 1.75);
  scenario.distance_m = scenario.steps * 0.75;
  const pedonav::core::SimulatedWalk walk = pedonav::core::simulate_walk(scenario);
  std::vector<Sample> samples;
  std::merge(walk.accelerometer.begin(), walk.accelerometer.end(), walk.gyroscope.begin(),
             walk.gyroscope.end(), std::back_inserter(samples),
             [](const Sample& a, const Sample& b) { return a.t_ns < b.t_ns; });
  return samples;
}

void run(benchmark::State& state, pedonav::core::Mode mode, double accel_hz, double gyro_hz) {
  const std::vector<Sample> samples = simulated_samples(accel_hz, gyro_hz, 300.0);
  pedonav::core::PipelineSettings settings = pedonav::core::settings_for(mode);
  settings.calibration = pedonav::core::saleh2012_calibration();
  for (auto _ : state) {
    pedonav::core::Pipeline pipeline(settings);
    pipeline.add(samples);
    pipeline.finish();
    benchmark::DoNotOptimize(pipeline.summary());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(samples.size()));
}

void BM_PipelineDefault50x67Hz(benchmark::State& state) {
  run(state, pedonav::core::Mode::kDefault, 50.0, 67.0);
}
void BM_PipelinePaper50x67Hz(benchmark::State& state) {
  run(state, pedonav::core::Mode::kPaper, 50.0, 67.0);
}
void BM_PipelineDefault500x500Hz(benchmark::State& state) {
  run(state, pedonav::core::Mode::kDefault, 500.0, 500.0);
}

BENCHMARK(BM_PipelineDefault50x67Hz)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PipelinePaper50x67Hz)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PipelineDefault500x500Hz)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
