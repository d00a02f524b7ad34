// The service's cost of one client batch without HTTP: SessionService::ingest_batch of a 200-sample
// JSON body (parse, pipeline, SQLite commit, acknowledgement) on a file in a fresh directory
// (PEDONAV_BENCH_DIR, default the system temporary directory), and the parse alone. Set beside
// pedonav_loadgen's figures, it tells the service's share of a batch from the HTTP server's.
// Items are samples (BM_GapFills: batches). Run: build/release/bench/ingest_benchmark
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "bench/batch_template.h"
#include "bench/bench_service.h"
#include "formats/batch_codec.h"
#include "service/session_service.h"
#include "storage/store.h"

namespace {

using pedonav::bench::BatchTemplate;

constexpr double kRateHz = 100.0;  // per sensor, as pedonav_loadgen's phones

void BM_ParseBatch(benchmark::State& state) {
  const BatchTemplate batch(kRateHz);
  const std::string body = batch.body(7);
  for (auto _ : state) {
    benchmark::DoNotOptimize(pedonav::formats::parse_batch(body, 50'000));
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(batch.samples()));
}
BENCHMARK(BM_ParseBatch);

// range(0) sessions fed round robin, each a batch a second of walk, as phones on one server.
void BM_IngestBatch(benchmark::State& state) {
  {
    pedonav::bench::BenchService service("pedonav_ingest_bench");
    pedonav::service::SessionService& sessions = service.sessions();
    const auto count = static_cast<std::size_t>(state.range(0));
    std::vector<std::string> ids;
    for (std::size_t i = 0; i < count; ++i) {
      ids.push_back(
          sessions.create_session("bench", nlohmann::json::object(), std::nullopt).session.id);
    }
    const BatchTemplate batch(kRateHz);
    std::vector<std::string> bodies;  // built ahead: the loop times the service only
    constexpr std::int64_t kPrepared = 512;
    for (std::int64_t seq = 0; seq < kPrepared; ++seq) bodies.push_back(batch.body(seq));
    std::int64_t round = 0;
    std::size_t next = 0;
    for (auto _ : state) {
      if (round == kPrepared) {
        state.SkipWithError("more batches than prepared: lower --benchmark_min_time");
        break;
      }
      const pedonav::service::IngestAck ack =
          sessions.ingest_batch("bench", ids[next], bodies[static_cast<std::size_t>(round)]);
      if (ack.duplicate || ack.accepted_samples != batch.samples()) {
        state.SkipWithError("a batch was not accepted as new");
        break;
      }
      if (++next == count) {
        next = 0;
        ++round;
      }
    }
    state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(batch.samples()));
  }
}
BENCHMARK(BM_IngestBatch)->ArgName("sessions")->Arg(64)->Arg(512)->UseRealTime();

// One session of range(0) one-second batches posted in order (range(1) = 0), in reverse (1: every
// batch but the first fills a gap, the costliest order), or in order with every 10th batch held
// back and posted 5 batches later (2: a phone retrying a lost batch). Time is per session.
void BM_GapFills(benchmark::State& state) {
  {
    pedonav::bench::BenchService service("pedonav_gap_fill_bench");
    pedonav::service::SessionService& sessions = service.sessions();
    const BatchTemplate batch(kRateHz);
    const auto count = state.range(0);
    std::vector<std::string> bodies;
    for (std::int64_t seq = 0; seq < count; ++seq) bodies.push_back(batch.body(seq));
    std::vector<std::int64_t> order;
    for (std::int64_t seq = 0; seq < count; ++seq) order.push_back(seq);
    if (state.range(1) == 1) std::reverse(order.begin(), order.end());
    if (state.range(1) == 2) {
      for (std::size_t i = 0; i + 5 < order.size(); i += 10) std::swap(order[i], order[i + 5]);
    }
    for (auto _ : state) {
      const std::string id =
          sessions.create_session("bench", nlohmann::json::object(), std::nullopt).session.id;
      for (const std::int64_t seq : order) {
        const pedonav::service::IngestAck ack =
            sessions.ingest_batch("bench", id, bodies[static_cast<std::size_t>(seq)]);
        if (ack.duplicate || ack.accepted_samples != batch.samples()) {
          state.SkipWithError("a batch was not accepted as new");
          break;
        }
      }
    }
    state.SetItemsProcessed(state.iterations() * count);
  }
}
BENCHMARK(BM_GapFills)
    ->ArgNames({"batches", "order"})
    ->Args({600, 0})
    ->Args({600, 1})
    ->Args({600, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
