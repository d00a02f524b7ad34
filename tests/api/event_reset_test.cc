// The event stream corrects what it sent: a gap filled late changes steps the stream has already
// sent, and the stream says so (`event: reset` with the first changed index), then sends the
// recomputed steps from there; a reconnect that names the reset's generation gets no second reset.
#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "tests/api/service_fixture.h"

namespace pedonav::api {
namespace {

using nlohmann::json;

// What a stream has written so far, read by the test while the stream runs on its own thread.
class StreamText {
 public:
  bool append(std::string_view chunk) {
    const std::lock_guard lock(mutex_);
    text_ += chunk;
    grown_.notify_all();
    return true;
  }
  // Waits (at most a minute: a loaded machine) until `done` holds of the text.
  bool wait_until(const std::function<bool(const std::string&)>& done) {
    std::unique_lock lock(mutex_);
    return grown_.wait_for(lock, std::chrono::minutes(1), [&] { return done(text_); });
  }
  std::string text() {
    const std::lock_guard lock(mutex_);
    return text_;
  }

 private:
  std::mutex mutex_;
  std::condition_variable grown_;
  std::string text_;
};

TEST_F(ServiceTest, EventStreamResetsTheStepsAGapFillChanged) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  const std::vector<json> batches = one_second_batches(walk);
  const std::string id = create();
  const std::string path = "/v1/sessions/" + id;
  for (std::size_t seq = 0; seq < 30; ++seq) {
    if (seq != 10) call_json("POST", path + "/batches", batches[seq]);
  }
  const std::vector<json> before = call_json("GET", path + "/steps?limit=1000")["steps"];
  const Response response = call("GET", path + "/events");
  ASSERT_EQ(response.status, 200) << response.body;
  StreamText stream;
  std::thread reader(
      [&] { response.stream([&](std::string_view c) { return stream.append(c); }); });
  // Ends the session, and so the stream, however the test leaves.
  bool ended = false;
  const auto end_and_join = [&] {
    if (ended) return;
    ended = true;
    call("POST", path + "/end", "{}");
    reader.join();
  };
  struct Finally {
    std::function<void()> run;
    ~Finally() { run(); }
  } finally{end_and_join};
  const auto has = [](const std::string& what, std::size_t from = 0) {
    return [what, from](const std::string& text) {
      return text.find(what, from) != std::string::npos;
    };
  };
  ASSERT_TRUE(stream.wait_until(has("id: " + std::to_string(before.size() - 1) + "\n")));

  call_json("POST", path + "/batches", batches[10]);  // the gap filled
  const std::vector<json> after = call_json("GET", path + "/steps?limit=1000")["steps"];
  std::size_t first_changed = 0;
  while (first_changed < before.size() && before[first_changed] == after[first_changed]) {
    ++first_changed;
  }
  ASSERT_LT(first_changed, before.size());  // it changed steps the stream had sent
  ASSERT_TRUE(stream.wait_until(has("event: reset\n")));
  const std::size_t reset_at = stream.text().find("event: reset\n");
  // The recomputed steps from the reset on, then the end.
  ASSERT_TRUE(stream.wait_until(has("id: " + std::to_string(after.size() - 1) + "\n", reset_at)));
  end_and_join();
  const std::string text = stream.text();
  const json reset =
      json::parse(text.substr(reset_at + 19, text.find('\n', reset_at + 19) - reset_at - 19));
  EXPECT_LE(reset["from_index"].get<std::size_t>(), first_changed);
  const std::string resent =
      "id: " + std::to_string(reset["from_index"].get<std::size_t>()) + "\nevent: step\ndata: ";
  const std::size_t resent_at = text.find(resent, reset_at);
  ASSERT_NE(resent_at, std::string::npos);
  const json step = json::parse(
      text.substr(resent_at + resent.size(),
                  text.find('\n', resent_at + resent.size()) - resent_at - resent.size()));
  EXPECT_EQ(step, after[reset["from_index"].get<std::size_t>()]);
  EXPECT_NE(text.find("event: end\n"), std::string::npos);

  // A stream opened without a generation names its own first.
  EXPECT_EQ(text.find("event: generation\ndata: "), text.find("event: "));
  // A client that reconnects with the reset's generation has its steps: no second reset; one
  // with a generation this session never had is told that every step may have changed.
  const auto reconnect = [&](std::uint64_t generation) {
    std::string all;
    call("GET", path + "/events?since=" + std::to_string(after.size()) +
                    "&generation=" + std::to_string(generation))
        .stream([&](std::string_view c) {
          all += c;
          return true;
        });
    return all;
  };
  EXPECT_EQ(reconnect(reset["generation"].get<std::uint64_t>()).find("event: reset"),
            std::string::npos);
  const std::string unknown = reconnect(0);
  EXPECT_NE(unknown.find("event: reset\ndata: {\"from_index\":0,"), std::string::npos) << unknown;
}

}  // namespace
}  // namespace pedonav::api
