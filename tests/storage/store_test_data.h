#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <string>

#include "storage/store.h"

// The records the store tests write, shared by the tests of both backends.
namespace pedonav::storage::test {

inline SessionRecord session_record(const std::string& id, const std::string& owner = "alice",
                                    std::int64_t created_at_ms = 1000) {
  SessionRecord session;
  session.id = id;
  session.owner = owner;
  session.device_id = "pixel-7";
  session.name = "walk " + id;
  session.created_at_ms = created_at_ms;
  session.settings_json = R"({"mode":"default"})";
  session.summary_json = "{}";
  return session;
}

inline core::Step make_step(std::uint64_t index) {
  core::Step step;
  step.index = index;
  step.t_ns = 1'000'000'000 + static_cast<std::int64_t>(index) * 550'000'000;
  step.length_m = 0.75;
  step.heading_rad = 0.01 * static_cast<double>(index);
  step.position_m = {0.1 * static_cast<double>(index), 0.75 * static_cast<double>(index + 1)};
  return step;
}

inline core::TrackPoint make_point(std::int64_t t_ns) {
  core::TrackPoint point;
  point.t_ns = t_ns;
  point.heading_rad = 1.0e-9 * static_cast<double>(t_ns);
  point.position_m = {1.5, -2.25};
  point.ins_position_m = {3.0, 4.0, -5.0};
  point.ins_velocity_mps = {0.5, -0.25, 0.125};
  point.accel_magnitude_mps2 = 9.81;
  return point;
}

// A ~7 KB payload whose bytes depend on seq, with NULs in it.
inline std::string payload_for(std::int64_t seq) {
  std::string payload(7000, '\0');
  for (std::size_t i = 0; i < payload.size(); ++i) {
    payload[i] = static_cast<char>((static_cast<std::size_t>(seq) * 31 + i * 7) % 256);
  }
  return payload;
}

inline BatchWrite batch_write(const std::string& session_id, std::int64_t seq) {
  BatchWrite write;
  write.session_id = session_id;
  write.batch.seq = seq;
  write.batch.sample_count = 200;
  write.batch.received_at_ms = 5000 + seq;
  write.batch.payload = payload_for(seq);
  write.summary_json = R"({"batches_seen":)" + std::to_string(seq) + "}";
  return write;
}

// The StoreError that fn throws; the test fails when it throws none.
template <typename Fn>
std::string store_error(Fn&& fn) {
  try {
    fn();
  } catch (const StoreError& error) {
    return error.what();
  }
  ADD_FAILURE() << "expected a StoreError";
  return "";
}

}  // namespace pedonav::storage::test
