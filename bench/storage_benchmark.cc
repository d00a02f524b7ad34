// SQLite Store append_batch throughput: one call per client batch of 200 samples, as the service
// makes them (a ~7 KB payload, 3 steps, 10 track points, a summary rewrite), on a file in a fresh
// directory (PEDONAV_BENCH_DIR, default the system temporary directory; use a real disk, not
// tmpfs). Items are samples, so items_per_second is comparable with the 2 M samples/s target.
// Run: build/release/bench/storage_benchmark --benchmark_filter=AppendBatch
#include <benchmark/benchmark.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "bench/bench_dir.h"
#include "storage/store.h"

namespace {

using pedonav::storage::BatchWrite;
using pedonav::storage::Store;

constexpr std::int64_t kSamplesPerBatch = 200;
constexpr std::size_t kPayloadBytes = 7 * 1024;
constexpr int kMaxThreads = 16;
constexpr int kMaxSessionsPerThread = 64;

// One database per benchmark run, shared by its threads; each thread writes its own sessions,
// round robin: range(0) of them. One session per thread is the best case (the batches of a group
// share their leaf pages); a live service has thousands of sessions, each sending a batch every
// second or two, so that its batches rarely share a page.
struct Fixture {
  std::filesystem::path dir;
  std::unique_ptr<Store> store;
};
Fixture* fixture = nullptr;

// Gives a prepared batch a new seq and new step indices and times, so rows are never replaced.
void renumber(BatchWrite& write, std::int64_t seq) {
  write.batch.seq = seq;
  const std::int64_t t0_ns = seq * 2'000'000'000;
  for (std::size_t i = 0; i < write.new_steps.size(); ++i) {
    write.new_steps[i].index = static_cast<std::uint64_t>(seq) * 3 + i;
    write.new_steps[i].t_ns = t0_ns + static_cast<std::int64_t>(i) * 600'000'000;
  }
  for (std::size_t i = 0; i < write.new_track_points.size(); ++i) {
    write.new_track_points[i].t_ns = t0_ns + static_cast<std::int64_t>(i) * 100'000'000;
  }
}

BatchWrite make_batch(const std::string& session_id, std::int64_t seq) {
  BatchWrite write;
  write.session_id = session_id;
  write.batch.seq = seq;
  write.batch.sample_count = kSamplesPerBatch;
  write.batch.received_at_ms = 1'700'000'000'000 + seq;
  write.batch.payload.resize(kPayloadBytes);
  for (std::size_t i = 0; i < kPayloadBytes; ++i) {
    write.batch.payload[i] =
        static_cast<char>((i * 2654435761u + static_cast<std::size_t>(seq)) >> 7);
  }
  pedonav::core::Step step;
  step.length_m = 0.75;
  step.heading_rad = 0.1;
  step.position_m = {1.0, 2.0};
  write.new_steps.assign(3, step);
  pedonav::core::TrackPoint point;
  point.heading_rad = 0.1;
  point.position_m = {1.0, 2.0};
  point.ins_position_m = {1.0, 2.0, 3.0};
  point.ins_velocity_mps = {0.1, 0.2, 0.3};
  point.accel_magnitude_mps2 = 9.8;
  write.new_track_points.assign(10, point);
  write.summary_json = std::string(400, 'x');
  renumber(write, seq);
  return write;
}

void BM_AppendBatch(benchmark::State& state) {
  if (state.thread_index() == 0) {
    fixture = new Fixture{pedonav::bench::bench_dir("pedonav_storage_bench"), nullptr};
    std::filesystem::remove_all(fixture->dir);
    std::filesystem::create_directories(fixture->dir);
    fixture->store = pedonav::storage::open_sqlite_store((fixture->dir / "bench.db").string());
    for (int t = 0; t < kMaxThreads * kMaxSessionsPerThread; ++t) {
      pedonav::storage::SessionRecord session;
      session.id = "session-" + std::to_string(t);
      session.summary_json = "{}";
      fixture->store->create_session(session);
    }
  }
  const auto sessions = static_cast<std::int64_t>(state.range(0));
  // Batches are built ahead so the loop times the store only; batch i goes to session i % sessions.
  constexpr std::int64_t kPrepared = 256;
  std::vector<BatchWrite> batches;
  for (std::int64_t i = 0; i < kPrepared; ++i) {
    const std::int64_t session = state.thread_index() * kMaxSessionsPerThread + i % sessions;
    batches.push_back(make_batch("session-" + std::to_string(session), 0));
  }
  std::int64_t seq = 0;
  for (auto _ : state) {  // starts once thread 0 has opened the store
    BatchWrite& write = batches[static_cast<std::size_t>(seq % kPrepared)];
    renumber(write, seq++);
    if (!fixture->store->append_batch(write)) state.SkipWithError("batch rejected");
  }
  state.SetItemsProcessed(state.iterations() * kSamplesPerBatch);
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(kPayloadBytes));
  if (state.thread_index() == 0) {  // every thread has left the loop
    fixture->store.reset();
    std::filesystem::remove_all(fixture->dir);
    delete fixture;
    fixture = nullptr;
  }
}
BENCHMARK(BM_AppendBatch)
    ->ArgName("sessions_per_thread")
    ->Arg(1)
    ->Arg(kMaxSessionsPerThread)
    ->Threads(1)
    ->Threads(4)
    ->Threads(16)
    ->UseRealTime()
    ->MinTime(3.0);

}  // namespace

BENCHMARK_MAIN();
