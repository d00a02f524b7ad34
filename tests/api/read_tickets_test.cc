// The event stream's read tickets on their own: random, bound to an owner and a session, expiring
// on the injected clock, bounded in number, safe to share between threads; and the bounds on the
// streams they open, as the router answers them.
#include "api/read_tickets.h"

#include <gtest/gtest.h>

#include <set>
#include <thread>
#include <vector>

#include "tests/api/service_fixture.h"

namespace pedonav::api {
namespace {

using std::chrono::seconds;

class ReadTicketsTest : public ::testing::Test {
 protected:
  ReadTickets make(ReadTicketSettings settings = {}) {
    return ReadTickets(settings, [this] { return now_; });
  }
  std::chrono::steady_clock::time_point now_{seconds(1000)};
};

TEST_F(ReadTicketsTest, TicketsAre64HexDigitsAndNeverRepeat) {
  ReadTickets tickets = make();
  std::set<std::string> seen;
  for (int i = 0; i < 200; ++i) {
    const std::string ticket = tickets.issue("alice", "walk");
    ASSERT_EQ(ticket.size(), 64u);
    EXPECT_EQ(ticket.find_first_not_of("0123456789abcdef"), std::string::npos) << ticket;
    EXPECT_TRUE(seen.insert(ticket).second) << ticket;
  }
}

TEST_F(ReadTicketsTest, AdmitsItsSessionUntilItsLifetimeHasPassed) {
  ReadTickets tickets = make({.lifetime = seconds(60)});
  const std::string ticket = tickets.issue("alice", "walk");
  EXPECT_EQ(tickets.owner_for(ticket, "walk"), "alice");
  now_ += seconds(59);
  EXPECT_EQ(tickets.owner_for(ticket, "walk"), "alice");  // more than once while it lives
  now_ += seconds(1);
  EXPECT_EQ(tickets.owner_for(ticket, "walk"), std::nullopt);
  now_ -= seconds(30);  // a clock that went back does not revive it: it was pruned
  EXPECT_EQ(tickets.owner_for(ticket, "walk"), std::nullopt);
}

TEST_F(ReadTicketsTest, IsBoundToItsOwnerAndSession) {
  ReadTickets tickets = make();
  const std::string alices = tickets.issue("alice", "walk");
  const std::string bobs = tickets.issue("bob", "walk");
  const std::string keyless = tickets.issue("", "walk");
  EXPECT_EQ(tickets.owner_for(alices, "walk"), "alice");
  EXPECT_EQ(tickets.owner_for(bobs, "walk"), "bob");
  EXPECT_EQ(tickets.owner_for(keyless, "walk"), "");
  EXPECT_EQ(tickets.owner_for(alices, "walk-2"), std::nullopt);
  EXPECT_EQ(tickets.owner_for(alices, "wal"), std::nullopt);
  EXPECT_EQ(tickets.owner_for(alices, ""), std::nullopt);
}

TEST_F(ReadTicketsTest, RefusesAlteredOrMalformedTickets) {
  ReadTickets tickets = make();
  const std::string ticket = tickets.issue("alice", "walk");
  std::string altered = ticket;
  altered.back() = altered.back() == '0' ? '1' : '0';  // the lookup part intact, the rest not
  EXPECT_EQ(tickets.owner_for(altered, "walk"), std::nullopt);
  EXPECT_EQ(tickets.owner_for(ticket.substr(0, 63), "walk"), std::nullopt);
  EXPECT_EQ(tickets.owner_for(ticket + "0", "walk"), std::nullopt);
  EXPECT_EQ(tickets.owner_for(ticket.substr(0, 16), "walk"), std::nullopt);
  EXPECT_EQ(tickets.owner_for("", "walk"), std::nullopt);
  EXPECT_EQ(tickets.owner_for(std::string(64, '0'), "walk"), std::nullopt);
}

TEST_F(ReadTicketsTest, HoldsAtMostMaxTicketsAndDropsTheOldest) {
  ReadTickets tickets = make({.max_tickets = 3});
  std::vector<std::string> issued;
  for (int i = 0; i < 5; ++i) {
    issued.push_back(tickets.issue("alice", "walk"));
    now_ += seconds(1);
    EXPECT_LE(tickets.size(), 3u);
  }
  EXPECT_EQ(tickets.size(), 3u);
  EXPECT_EQ(tickets.owner_for(issued[0], "walk"), std::nullopt);
  EXPECT_EQ(tickets.owner_for(issued[1], "walk"), std::nullopt);
  for (std::size_t i = 2; i < 5; ++i) EXPECT_EQ(tickets.owner_for(issued[i], "walk"), "alice") << i;
}

TEST_F(ReadTicketsTest, OneOwnerCannotPushOutAnothersTickets) {
  ReadTickets tickets = make({.max_tickets = 10, .max_tickets_per_owner = 3});
  const std::string bobs = tickets.issue("bob", "walk");
  std::vector<std::string> alices;
  for (int i = 0; i < 50; ++i) {
    alices.push_back(tickets.issue("alice", "walk"));
    now_ += seconds(1);
  }
  EXPECT_EQ(tickets.owner_for(bobs, "walk"), "bob");
  EXPECT_EQ(tickets.size(), 4u);  // bob's and alice's last three
  for (std::size_t i = 0; i < 47; ++i)
    EXPECT_EQ(tickets.owner_for(alices[i], "walk"), std::nullopt);
  for (std::size_t i = 47; i < 50; ++i) EXPECT_EQ(tickets.owner_for(alices[i], "walk"), "alice");
  // Bob's live ticket at the front keeps pruning from reaching alice's dropped keys: they are
  // compacted, not kept for the tickets' lifetime.
  for (int i = 0; i < 1000; ++i) tickets.issue("alice", "walk");
  EXPECT_LE(tickets.order_size(), 2 * tickets.size() + 16);
  EXPECT_EQ(tickets.owner_for(bobs, "walk"), "bob");
  // A cap of one keeps exactly the latest, and the others' caps still hold after expiry.
  ReadTickets single = make({.lifetime = seconds(60), .max_tickets_per_owner = 1});
  const std::string first = single.issue("alice", "walk");
  const std::string second = single.issue("alice", "walk");
  EXPECT_EQ(single.owner_for(first, "walk"), std::nullopt);
  EXPECT_EQ(single.owner_for(second, "walk"), "alice");
  now_ += seconds(61);
  EXPECT_EQ(single.owner_for(second, "walk"), std::nullopt);
  EXPECT_EQ(single.size(), 0u);
  EXPECT_EQ(single.owner_for(single.issue("alice", "walk"), "walk"), "alice");
}

TEST_F(ReadTicketsTest, PrunesExpiredTicketsAsTimePasses) {
  ReadTickets tickets = make({.lifetime = seconds(60)});
  for (int i = 0; i < 10; ++i) tickets.issue("alice", "walk");
  now_ += seconds(30);
  const std::string later = tickets.issue("alice", "walk");
  EXPECT_EQ(tickets.size(), 11u);
  now_ += seconds(30);  // the first ten expire, the last lives 30 s more
  EXPECT_EQ(tickets.owner_for(later, "walk"), "alice");
  EXPECT_EQ(tickets.size(), 1u);
  now_ += seconds(30);
  EXPECT_EQ(tickets.owner_for(later, "walk"), std::nullopt);
  EXPECT_EQ(tickets.size(), 0u);
}

TEST_F(ReadTicketsTest, ThreadsIssueAndCheckAtOnce) {
  ReadTickets tickets(ReadTicketSettings{.max_tickets = 100});  // the real clock
  std::vector<std::thread> threads;
  std::vector<int> admitted(4, 0);
  for (std::size_t t = 0; t < admitted.size(); ++t) {
    threads.emplace_back([&tickets, &admitted, t] {
      const std::string owner = "owner-" + std::to_string(t);
      for (int i = 0; i < 500; ++i) {
        const std::string ticket = tickets.issue(owner, "walk");
        // Another thread may have pushed it out already (100 held of 2000): never to another owner.
        const std::optional<std::string> found = tickets.owner_for(ticket, "walk");
        if (found) {
          EXPECT_EQ(*found, owner);
          ++admitted[t];
        }
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  EXPECT_LE(tickets.size(), 100u);
  for (const int count : admitted) EXPECT_GT(count, 0);
}

// The event streams' bounds (api/event_streams.h) as the router answers them: a fifth stream on
// one read ticket is 429, the 257th on the server 503, each with Retry-After, and a stream's place
// is free again once its response (the stream) is gone.
TEST_F(ServiceTest, EventStreamsBeyondTheirBoundsAre429And503WithRetryAfter) {
  const std::string id = create();
  const std::string events = "/v1/sessions/" + id + "/events";
  const std::string ticket = call_json("POST", events + "/ticket")["ticket"].get<std::string>();
  const auto retry_after = [](const Response& response) {
    for (const auto& [name, value] : response.headers) {
      if (name == "Retry-After") return value;
    }
    return std::string();
  };
  std::vector<Response> open;
  for (int i = 0; i < 4; ++i) {
    open.push_back(call("GET", events + "?ticket=" + ticket));
    ASSERT_EQ(open.back().status, 200);
  }
  const Response per_ticket = call("GET", events + "?ticket=" + ticket);
  EXPECT_EQ(per_ticket.status, 429) << per_ticket.body;
  EXPECT_EQ(retry_after(per_ticket), "5");
  while (open.size() < 256) {
    open.push_back(call("GET", events));
    ASSERT_EQ(open.back().status, 200) << open.size();
  }
  const Response total = call("GET", events);
  EXPECT_EQ(total.status, 503) << total.body;
  EXPECT_EQ(retry_after(total), "5");
  EXPECT_EQ(total.content_type, "application/problem+json");
  const std::string metrics = call("GET", "/metrics").body;
  EXPECT_NE(metrics.find("\npedonav_event_streams_open 256\n"), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("\npedonav_event_streams_refused_total 2\n"), std::string::npos);
  open.pop_back();
  EXPECT_EQ(call("GET", events).status, 200);
}

}  // namespace
}  // namespace pedonav::api
