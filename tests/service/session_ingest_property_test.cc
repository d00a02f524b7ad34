// A random client that will catch the next ingest bug: it posts a walk as batches of random lengths
// and array orders, holds some back to fill the gaps late, retries, restarts the service, and sends
// bad batches (a clock jump, a changed body under an acknowledged seq, a fill shifted in time).
// Invariant: the session equals the engine fed exactly the samples of the batches acknowledged
// with 200, and a refused batch changes nothing. Seeds: PEDONAV_INGEST_PROPERTY_SEEDS (default 4;
// `make fuzz` runs more).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "core/pipeline.h"
#include "core/simulator.h"
#include "core/stream_merger.h"
#include "service/service_error.h"
#include "service/session_service.h"
#include "storage/store.h"
#include "tests/service/walk_batches.h"

namespace pedonav::service {
namespace {

using nlohmann::json;
constexpr std::int64_t kNsPerS = 1'000'000'000;

struct Batch {
  std::int64_t seq = 0;
  std::vector<core::Sample> samples;
  bool gyroscope_first = false;
};

std::string text_of(const Batch& batch) {
  json body = {{"seq", batch.seq}};
  const auto add = [&](core::Sensor sensor) {
    const std::string key(core::sensor_name(sensor));
    body[key] = json::array();
    for (const core::Sample& s : batch.samples) {
      if (s.sensor == sensor) body[key].push_back({s.t_ns, s.value.x(), s.value.y(), s.value.z()});
    }
  };
  add(batch.gyroscope_first ? core::Sensor::kGyroscope : core::Sensor::kAccelerometer);
  add(batch.gyroscope_first ? core::Sensor::kAccelerometer : core::Sensor::kGyroscope);
  return body.dump();
}

Batch shifted(Batch batch, std::int64_t shift_ns) {
  for (core::Sample& s : batch.samples) s.t_ns += shift_ns;
  return batch;
}

class RandomClient {
 public:
  // Odd seeds keep only 8 steps in memory: the older ones come from the store.
  RandomClient(std::uint64_t seed, const std::filesystem::path& db) : rng_(seed), db_(db) {
    if (seed % 2 == 1) limits_.resident_steps = 8;
    restart();
    id_ = sessions_->create_session("", json::object(), std::nullopt).session.id;
  }

  // Posts every batch of the walk, in an order and with mistakes chosen by the seed.
  void run(const core::SimulatedWalk& walk) {
    std::vector<Batch> batches = cut(walk);
    std::vector<Batch> held;
    for (const Batch& batch : batches) {
      if (chance(0.2)) {
        held.push_back(batch);  // filled late
      } else {
        post(batch);
      }
      if (!held.empty() && chance(0.15)) {
        const std::size_t i = pick(held.size());
        post(held[i]);
        held.erase(held.begin() + static_cast<std::ptrdiff_t>(i));
      }
      mistakes(batches);
      if (chance(0.05)) restart();
    }
    for (const Batch& batch : held) post(batch);
    // Whatever the seed chose, one clock jump and one changed body: both refused.
    EXPECT_FALSE(post(shifted(batches.back(), 3 * 3600 * kNsPerS))) << "clock jump";
    const auto some = acknowledged_.begin();
    EXPECT_FALSE(post(shifted(
        {.seq = some->first, .samples = some->second, .gyroscope_first = false}, kNsPerS / 3)))
        << "changed body";
    sessions_->end_session("", id_);
  }

  std::uint64_t fills_from_checkpoint() const { return sessions_->fill_replays().from_checkpoint; }

  void expect_equals_engine() {
    std::vector<core::Sample> acknowledged;
    for (const auto& [seq, samples] : acknowledged_) {
      acknowledged.insert(acknowledged.end(), samples.begin(), samples.end());
    }
    core::Pipeline pipeline;
    pipeline.add(core::time_ordered(acknowledged));
    pipeline.finish();
    expect_same_steps(sessions_->steps("", id_, 0, 100'000), pipeline.steps());
    const std::vector<core::TrackPoint> track = sessions_->track("", id_, INT64_MIN, 1'000'000);
    const std::vector<core::TrackPoint> expected = pipeline.take_track_points();
    ASSERT_EQ(track.size(), expected.size());
    for (std::size_t i = 0; i < track.size(); ++i) {
      EXPECT_EQ(track[i].t_ns, expected[i].t_ns) << i;
      EXPECT_EQ(track[i].position_m, expected[i].position_m) << i;
      EXPECT_EQ(track[i].ins_velocity_mps, expected[i].ins_velocity_mps) << i;
    }
    EXPECT_EQ(sessions_->get_session("", id_).result.engine.late_samples, 0u);
    EXPECT_GT(accepted_, 0u);
    EXPECT_GE(refused_, 2u);
  }

 private:
  bool chance(double p) { return std::uniform_real_distribution<double>(0.0, 1.0)(rng_) < p; }
  std::size_t pick(std::size_t n) {
    return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng_);
  }

  // The walk cut into consecutive batches of 0.2-15 s.
  std::vector<Batch> cut(const core::SimulatedWalk& walk) {
    std::vector<core::Sample> all = walk.accelerometer;
    all.insert(all.end(), walk.gyroscope.begin(), walk.gyroscope.end());
    all = core::time_ordered(all);
    std::vector<Batch> batches;
    std::size_t i = 0;
    while (i < all.size()) {
      // Mostly short, so that gap fills find checkpoints (every 16 batches); a tenth long.
      const double length_s = chance(0.1) ? std::uniform_real_distribution<double>(4.0, 15.0)(rng_)
                                          : std::uniform_real_distribution<double>(0.2, 2.0)(rng_);
      const auto length_ns = static_cast<std::int64_t>(length_s * kNsPerS);
      Batch batch{.seq = static_cast<std::int64_t>(batches.size()),
                  .samples = {},
                  .gyroscope_first = chance(0.5)};
      const std::int64_t end_ns = all[i].t_ns + length_ns;
      while (i < all.size() && all[i].t_ns < end_ns) batch.samples.push_back(all[i++]);
      batches.push_back(std::move(batch));
    }
    return batches;
  }

  void mistakes(const std::vector<Batch>& batches) {
    if (acknowledged_.empty()) return;
    const Batch& some = batches[pick(batches.size())];
    if (chance(0.15)) {  // a retry, the arrays perhaps in the other order
      const auto it =
          std::next(acknowledged_.begin(), static_cast<std::ptrdiff_t>(pick(acknowledged_.size())));
      Batch retry{.seq = it->first, .samples = it->second, .gyroscope_first = chance(0.5)};
      EXPECT_TRUE(post(retry)) << "retry of seq " << retry.seq;
    }
    if (chance(0.1)) {
      EXPECT_FALSE(post(shifted(some, 3 * 3600 * kNsPerS))) << "clock jump";
    }
    if (chance(0.1) && acknowledged_.count(some.seq) != 0) {
      EXPECT_FALSE(post(shifted(some, kNsPerS / 3))) << "changed body";
    }
    if (chance(0.1)) post(shifted(some, -kNsPerS / 2));  // fits or not, as its neighbours say
  }

  // True when acknowledged; checks that a refusal changed nothing.
  bool post(const Batch& batch) {
    const std::vector<std::int64_t> seqs_before = store_->batch_seqs(id_);
    const std::size_t steps_before = sessions_->steps("", id_, 0, 100'000).size();
    try {
      const IngestAck ack = sessions_->ingest_batch("", id_, text_of(batch));
      if (ack.duplicate) {
        EXPECT_EQ(acknowledged_.count(batch.seq), 1u) << "seq " << batch.seq;
      } else {
        EXPECT_EQ(acknowledged_.count(batch.seq), 0u) << "seq " << batch.seq;
        acknowledged_[batch.seq] = batch.samples;
      }
      ++accepted_;
      return true;
    } catch (const ServiceError& error) {
      ++refused_;
      EXPECT_EQ(store_->batch_seqs(id_), seqs_before)
          << "seq " << batch.seq << ": " << error.what();
      EXPECT_EQ(sessions_->steps("", id_, 0, 100'000).size(), steps_before);
      return false;
    }
  }

  void restart() {
    sessions_.reset();
    store_.reset();
    store_ = storage::open_sqlite_store(db_.string());
    sessions_ = std::make_unique<SessionService>(*store_, limits_, [] { return 0; });
  }

  std::mt19937_64 rng_;
  std::filesystem::path db_;
  std::unique_ptr<storage::Store> store_;
  std::unique_ptr<SessionService> sessions_;
  std::string id_;
  std::map<std::int64_t, std::vector<core::Sample>> acknowledged_;
  ServiceLimits limits_;
  std::size_t accepted_ = 0;
  std::size_t refused_ = 0;
};

TEST(SessionIngestPropertyTest, SessionEqualsTheEngineOnTheAcknowledgedSamples) {
  const char* seeds_env = std::getenv("PEDONAV_INGEST_PROPERTY_SEEDS");
  const std::uint64_t seeds = seeds_env != nullptr ? std::strtoull(seeds_env, nullptr, 10) : 4;
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("pedonav_ingest_property_" + std::to_string(getpid()));
  std::uint64_t fills_from_checkpoint = 0;
  for (std::uint64_t seed = 1; seed <= seeds; ++seed) {
    SCOPED_TRACE(::testing::Message() << "seed " << seed);
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    RandomClient client(seed, dir / "test.db");
    client.run(walk);
    client.expect_equals_engine();
    fills_from_checkpoint += client.fills_from_checkpoint();
  }
  EXPECT_GT(fills_from_checkpoint, 0u);  // the checkpoints were exercised
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace pedonav::service
