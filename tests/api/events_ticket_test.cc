// The event stream from a browser: POST .../events/ticket with the key, then GET .../events?ticket=
// without one (an EventSource sends no headers). What a ticket opens and what gets the 401 of a
// bad key: no ticket, an expired one, another session's, the key itself in the URL.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "core/simulator.h"
#include "tests/api/service_fixture.h"

namespace pedonav::api {
namespace {

using nlohmann::json;

const std::string kAlice = "alice-key-0123456789";
const std::string kBob = "bob-key-0123456789ab";

class EventsTicketTest : public ServiceTest {
 protected:
  void SetUp() override { open("alice:" + kAlice + ",bob:" + kBob); }

  // Alice's session `id` with the first seconds of the corridor, ended (so its stream ends too).
  void walked_session(const std::string& id, const std::string& key, std::size_t seconds) {
    call_json("PUT", "/v1/sessions/" + id, {{"device_id", "phone-1"}}, 201, key);
    const std::vector<json> batches =
        one_second_batches(core::simulate_walk(core::corridor_scenario()));
    for (std::size_t i = 0; i < seconds; ++i) {
      call_json("POST", "/v1/sessions/" + id + "/batches", batches[i], 200, key);
    }
    call_json("POST", "/v1/sessions/" + id + "/end", nullptr, 200, key);
  }

  std::string ticket_for(const std::string& id, const std::string& key) {
    const json answer =
        call_json("POST", "/v1/sessions/" + id + "/events/ticket", nullptr, 200, key);
    EXPECT_EQ(answer["expires_in_s"], 60);
    return answer["ticket"].get<std::string>();
  }

  // The whole event stream (the session has ended), or "" when the answer is not a stream.
  static std::string read_stream(const Response& response) {
    std::string text;
    if (!response.stream) return text;
    response.stream([&text](std::string_view chunk) {
      text += chunk;
      return true;
    });
    return text;
  }

  static std::size_t count(const std::string& text, const std::string& what) {
    std::size_t n = 0;
    for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) {
      ++n;
    }
    return n;
  }
};

TEST_F(EventsTicketTest, ATicketOpensTheStreamWithoutTheKey) {
  walked_session("walk", kAlice, 8);
  const std::size_t steps =
      call_json("GET", "/v1/sessions/walk", nullptr, 200, kAlice)["summary"]["steps"];
  ASSERT_GT(steps, 5u);
  const std::string ticket = ticket_for("walk", kAlice);
  EXPECT_EQ(ticket.size(), 64u);

  const Response response = call("GET", "/v1/sessions/walk/events?ticket=" + ticket);
  ASSERT_EQ(response.status, 200) << response.body;
  EXPECT_EQ(response.content_type, "text/event-stream");
  const std::string events = read_stream(response);
  EXPECT_EQ(count(events, "event: step\n"), steps);
  EXPECT_EQ(count(events, "event: end\n"), 1u);
  EXPECT_NE(events.find("id: 0\n"), std::string::npos);

  // Good more than once while it lives (the browser's own reconnects), resuming with since.
  const std::string resumed =
      read_stream(call("GET", "/v1/sessions/walk/events?since=3&ticket=" + ticket));
  EXPECT_EQ(count(resumed, "event: step\n"), steps - 3);
  EXPECT_EQ(resumed.find("id: 2\n"), std::string::npos);
}

TEST_F(EventsTicketTest, WithoutATicketOrKeyTheStreamIsRefusedAsABadKeyIs) {
  walked_session("walk", kAlice, 2);
  const Response no_ticket = call("GET", "/v1/sessions/walk/events");
  const Response bad_key = call("GET", "/v1/sessions/walk/events", "", "not-a-key-0123456789");
  EXPECT_EQ(no_ticket.status, 401);
  EXPECT_EQ(no_ticket.content_type, "application/problem+json");
  EXPECT_EQ(no_ticket.body, bad_key.body);
  const Response wrong = call("GET", "/v1/sessions/walk/events?ticket=" + std::string(64, 'a'));
  EXPECT_EQ(wrong.status, 401);
  EXPECT_EQ(wrong.body, bad_key.body);
  EXPECT_EQ(wrong.headers, bad_key.headers);  // WWW-Authenticate: Bearer
  EXPECT_EQ(call("GET", "/v1/sessions/walk/events?ticket=").status, 401);
  // The key in its header still opens it, and the ticket endpoint needs the key.
  EXPECT_EQ(call("GET", "/v1/sessions/walk/events", "", kAlice).status, 200);
  EXPECT_EQ(call("POST", "/v1/sessions/walk/events/ticket").status, 401);
}

TEST_F(EventsTicketTest, AnExpiredTicketIsRefused) {
  walked_session("walk", kAlice, 2);
  const std::string ticket = ticket_for("walk", kAlice);
  const Response bad_key = call("GET", "/v1/sessions/walk/events", "", "not-a-key-0123456789");
  ticket_now_ += std::chrono::seconds(59);
  EXPECT_EQ(call("GET", "/v1/sessions/walk/events?ticket=" + ticket).status, 200);
  ticket_now_ += std::chrono::seconds(1);
  const Response expired = call("GET", "/v1/sessions/walk/events?ticket=" + ticket);
  EXPECT_EQ(expired.status, 401);
  EXPECT_EQ(expired.body, bad_key.body);
  // A new one works again.
  EXPECT_EQ(call("GET", "/v1/sessions/walk/events?ticket=" + ticket_for("walk", kAlice)).status,
            200);
}

TEST_F(EventsTicketTest, AnotherSessionsTicketIsRefused) {
  walked_session("walk", kAlice, 2);
  walked_session("other", kAlice, 2);
  const std::string for_other = ticket_for("other", kAlice);
  EXPECT_EQ(call("GET", "/v1/sessions/walk/events?ticket=" + for_other).status, 401);
  EXPECT_EQ(call("GET", "/v1/sessions/other/events?ticket=" + for_other).status, 200);
  // Nor anywhere else: a ticket is no key for the session's other resources.
  EXPECT_EQ(call("GET", "/v1/sessions/other/summary?ticket=" + for_other).status, 401);
  EXPECT_EQ(call("GET", "/v1/sessions/other/steps?ticket=" + for_other).status, 401);
}

TEST_F(EventsTicketTest, ATicketOpensOnlyItsOwnersSession) {
  walked_session("walk", kAlice, 8);  // alice's walk has steps, bob's of the same id none
  walked_session("walk", kBob, 0);
  // Bob's ticket opens his own stream (answered, and ended as his session is), without a step.
  const Response bobs = call("GET", "/v1/sessions/walk/events?ticket=" + ticket_for("walk", kBob));
  ASSERT_EQ(bobs.status, 200) << bobs.body;
  const std::string bob_events = read_stream(bobs);
  EXPECT_EQ(count(bob_events, "event: step\n"), 0u);
  EXPECT_EQ(count(bob_events, "event: end\n"), 1u);
  const Response alices =
      call("GET", "/v1/sessions/walk/events?ticket=" + ticket_for("walk", kAlice));
  ASSERT_EQ(alices.status, 200) << alices.body;
  EXPECT_GT(count(read_stream(alices), "event: step\n"), 5u);
  // No ticket for a session the key does not have: as for any other route, 404.
  EXPECT_EQ(call("POST", "/v1/sessions/nobody/events/ticket", "", kAlice).status, 404);
}

TEST_F(EventsTicketTest, TheKeyIsNeverTakenFromTheUrl) {
  walked_session("walk", kAlice, 2);
  for (const std::string& query : {"ticket=" + kAlice, "key=" + kAlice, "api_key=" + kAlice,
                                   "access_token=" + kAlice, "authorization=Bearer%20" + kAlice}) {
    EXPECT_EQ(call("GET", "/v1/sessions/walk/events?" + query).status, 401) << query;
  }
}

TEST_F(EventsTicketTest, WithoutKeysTicketsWorkWithNoOwner) {
  open("");
  walked_session("walk", "", 8);
  const std::string ticket = ticket_for("walk", "");
  const Response response = call("GET", "/v1/sessions/walk/events?ticket=" + ticket);
  ASSERT_EQ(response.status, 200) << response.body;
  EXPECT_GT(count(read_stream(response), "event: step\n"), 0u);
  EXPECT_EQ(call("GET", "/v1/sessions/walk/events").status, 200);  // open as before
  // A ticket that is given must be good, with keys or without: one rule for the page.
  EXPECT_EQ(call("GET", "/v1/sessions/walk/events?ticket=" + std::string(64, 'a')).status, 401);
  ticket_now_ += std::chrono::seconds(60);
  EXPECT_EQ(call("GET", "/v1/sessions/walk/events?ticket=" + ticket).status, 401);
}

}  // namespace
}  // namespace pedonav::api
