#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_map>

namespace httplib {
class Stream;
}

namespace pedonav::server {

struct ConnectionLimits {
  std::size_t max_workers = 1024;        // threads serving requests, started on demand
  std::size_t max_connections = 10'000;  // open connections, idle ones included
  std::chrono::milliseconds keep_alive_timeout{10'000};  // idle between requests
  // From the first byte of a request to the blank line after its headers: a client slower than
  // this (one byte a second, "slowloris") gets 408 and is closed.
  std::chrono::milliseconds header_timeout{10'000};
  // A request waiting this long for a worker (every one held) is answered 503 with Retry-After.
  std::chrono::milliseconds queue_timeout{1'000};
  std::chrono::milliseconds read_timeout{30'000};  // for each read of a body
  std::chrono::milliseconds write_timeout{5'000};  // for each write of a response
};

// What the manager has counted since it started (for tests and /metrics).
struct ConnectionCounts {
  std::size_t open = 0;       // connections now open
  std::size_t workers = 0;    // threads now started
  std::size_t busy = 0;       // connections being served (or queued for a worker)
  std::size_t refused = 0;    // answered 503 because every worker was busy or too many were open
  std::size_t timed_out = 0;  // answered 408: headers too slow
};

// On a ConnectionManager's worker: whether the client of the connection it serves has closed its
// end (seen without reading: for a response that only writes, an event stream). False on any
// other thread.
bool client_hung_up();

// Holds the server's connections without a thread each. An idle keep-alive connection waits in
// one epoll set, read by no one; when the whole header block of its next request has arrived
// (peeked, not read) it goes to a worker thread, which serves requests on it while they come
// back to back, then hands it back. A thread is thus held only while a request is served (or a
// Server-Sent Events stream is open), slow headers hold none, idle connections past
// keep_alive_timeout are closed, and a request that finds every worker held for queue_timeout is
// answered 503 with Retry-After and its connection closed, rather than left waiting.
class ConnectionManager {
 public:
  // Serves one request read from the stream: cpp-httplib's Server::process_request. False, or
  // connection_closed, ends the connection.
  using ServeRequest =
      std::function<bool(httplib::Stream& stream, bool close_connection, bool& connection_closed)>;

  ConnectionManager(ConnectionLimits limits, ServeRequest serve);
  ~ConnectionManager();
  ConnectionManager(const ConnectionManager&) = delete;
  ConnectionManager& operator=(const ConnectionManager&) = delete;

  // An accepted socket; the manager owns it from here.
  void adopt(int fd);
  // Closes the idle connections, lets each busy one finish its request (answered with
  // Connection: close) and waits for the workers.
  void stop();
  ConnectionCounts counts() const;

  struct Connection;

 private:
  void run_events();  // the epoll thread
  void on_readable(Connection& connection);
  void expire_idle();  // keep-alive and header timeouts
  void dispatch(Connection& connection);
  void refuse(Connection& connection, int status);
  void close_locked(Connection& connection);
  void run_worker();
  void serve(Connection& connection);
  void park(Connection& connection);
  void watch(Connection& connection, bool readable);

  ConnectionLimits limits_;
  ServeRequest serve_request_;
  int epoll_fd_ = -1;
  int wake_fd_ = -1;  // eventfd: stop() wakes the epoll thread

  mutable std::mutex mutex_;                                                    // everything below
  std::unordered_map<std::uint64_t, std::unique_ptr<Connection>> connections_;  // by id
  std::deque<Connection*> ready_;  // waiting for a worker
  std::condition_variable work_;
  std::condition_variable workers_done_;
  std::size_t workers_ = 0;
  std::size_t idle_workers_ = 0;
  std::size_t serving_ = 0;  // connections in state kBusy: at most max_workers
  std::size_t refused_ = 0;
  std::size_t timed_out_ = 0;
  std::uint64_t last_id_ = 0;
  bool stopping_ = false;
  std::thread events_;
};

}  // namespace pedonav::server
