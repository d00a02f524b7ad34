#include "server/connection_manager.h"

#include <arpa/inet.h>
#include <httplib.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <optional>
#include <vector>

#include "api/problem.h"
#include "server/request_framing.h"

namespace pedonav::server {

using Clock = std::chrono::steady_clock;

struct ConnectionManager::Connection {
  enum class State {
    kIdle,     // in the epoll set, waiting for a whole header block
    kBusy,     // queued for or held by a worker
    kClosing,  // refused: the answer is sent, what the client still sends is drained
  };
  std::uint64_t id = 0;  // epoll's key: a closed connection's stale event finds nothing
  int fd = -1;
  State state = State::kIdle;
  // Bytes read from the socket: those from `taken` on are not yet consumed by a request. httplib
  // reads headers a byte at a time, so consuming advances an offset rather than erasing.
  std::string buffer;
  std::size_t taken = 0;
  std::string_view unread() const { return std::string_view(buffer).substr(taken); }
  Clock::time_point idle_since;
  Clock::time_point queued_at;                      // when it last began to wait for a worker
  std::optional<Clock::time_point> header_started;  // a partial header block is waiting
  std::string remote_ip, local_ip;
  int remote_port = 0, local_port = 0;
};

namespace {

constexpr std::size_t kPeekBytes = 16 * 1024;  // a header block longer than this is let through
                                               // for cpp-httplib to refuse (414, 431, 400)
constexpr std::size_t kReadBytes = 16 * 1024;
constexpr std::size_t kMaxEvents = 256;
constexpr auto kTick = std::chrono::milliseconds(100);  // how often timeouts are checked
constexpr auto kDrainTime = std::chrono::seconds(1);    // a refused connection, before it closes
// A client posting back to back sends its next request a moment after reading the answer: the
// worker waits this long for it before handing the connection back to the epoll set, which costs
// two thread switches (measured with 64 connections on the hello-world handler: 2 ms of waiting
// gave 0.8x cpp-httplib's own thread-per-connection pool, 10 ms 1.15x). Only while workers are
// plentiful and none is awaited.
constexpr int kLingerMs = 10;
constexpr auto kWorkerIdleExit = std::chrono::seconds(60);

thread_local int serving_fd = -1;  // the socket of the request this worker is serving

bool header_block_complete(std::string_view bytes) {
  return bytes.size() >= kPeekBytes || bytes.find("\r\n\r\n") != std::string_view::npos ||
         bytes.find("\n\n") != std::string_view::npos;
}

// What has arrived on a socket, after the connection's unread bytes, without reading it.
enum class Arrived { kNothing, kPartial, kHeaderBlock, kEnd, kError };

// A short look first: a request's header block usually ends within its first kQuickPeekBytes, and
// a look at everything would copy its body as well.
Arrived peek_header_block(int fd, std::string_view unread) {
  constexpr std::size_t kQuickPeekBytes = 1024;
  char peeked[kPeekBytes];
  for (const std::size_t size : {kQuickPeekBytes, kPeekBytes}) {
    const ssize_t n = ::recv(fd, peeked, size, MSG_PEEK | MSG_DONTWAIT);
    if (n < 0) {
      return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR ? Arrived::kNothing
                                                                       : Arrived::kError;
    }
    if (n == 0) return Arrived::kEnd;
    const std::string_view bytes(peeked, static_cast<std::size_t>(n));
    const bool complete = unread.empty() ? header_block_complete(bytes)
                                         : header_block_complete(std::string(unread) += bytes);
    if (complete) return Arrived::kHeaderBlock;
    if (static_cast<std::size_t>(n) < size) break;  // that is all that has arrived
  }
  return Arrived::kPartial;
}

int wait_for(int fd, short events, std::chrono::milliseconds timeout) {
  pollfd entry{fd, events, 0};
  int rc = 0;
  do {
    rc = ::poll(&entry, 1, static_cast<int>(timeout.count()));
  } while (rc < 0 && errno == EINTR);
  return rc;
}

// The address of either end of a socket, as cpp-httplib reports it in Request::remote_addr.
void address_of(int fd, bool peer, std::string& ip, int& port) {
  sockaddr_storage address{};
  socklen_t length = sizeof address;
  const int rc = peer ? getpeername(fd, reinterpret_cast<sockaddr*>(&address), &length)
                      : getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length);
  if (rc != 0) return;
  std::array<char, INET6_ADDRSTRLEN> text{};
  if (address.ss_family == AF_INET) {
    const auto& v4 = reinterpret_cast<const sockaddr_in&>(address);
    inet_ntop(AF_INET, &v4.sin_addr, text.data(), text.size());
    port = ntohs(v4.sin_port);
  } else if (address.ss_family == AF_INET6) {
    const auto& v6 = reinterpret_cast<const sockaddr_in6&>(address);
    inet_ntop(AF_INET6, &v6.sin6_addr, text.data(), text.size());
    port = ntohs(v6.sin6_port);
  }
  ip = text.data();
}

// A connection's socket as cpp-httplib's Stream, reading through the connection's buffer, so that
// bytes of the next request read with this one stay with the connection when it is parked. A
// request's bytes are given to the parser only while their framing is sound (RequestFraming): a
// read that would hand over a broken chunk size fails at once, so the body is refused with 400.
class ConnectionStream final : public httplib::Stream {
 public:
  ConnectionStream(ConnectionManager::Connection& connection, const ConnectionLimits& limits)
      : connection_(connection), limits_(limits), fd_(connection.fd) {}

  void begin_request() { framing_.reset(); }

  bool is_readable() const override {
    return !connection_.unread().empty() || wait_for(fd_, POLLIN, limits_.read_timeout) > 0;
  }
  bool is_writable() const override { return wait_for(fd_, POLLOUT, limits_.write_timeout) > 0; }

  ssize_t read(char* ptr, size_t size) override {
    if (framing_.broken()) return -1;
    std::string& buffer = connection_.buffer;
    if (connection_.unread().empty()) {
      if (wait_for(fd_, POLLIN, limits_.read_timeout) <= 0) return -1;
      buffer.resize(kReadBytes);
      ssize_t n = 0;
      do {
        n = ::recv(fd_, buffer.data(), buffer.size(), 0);
      } while (n < 0 && errno == EINTR);
      buffer.resize(n > 0 ? static_cast<std::size_t>(n) : 0);
      connection_.taken = 0;
      if (n <= 0) return n;
    }
    const std::size_t count = framing_.admit(std::string_view(buffer).substr(
        connection_.taken, std::min(size, buffer.size() - connection_.taken)));
    if (count == 0) return -1;  // the framing is broken: nothing more of this request is read
    std::memcpy(ptr, buffer.data() + connection_.taken, count);
    connection_.taken += count;
    return static_cast<ssize_t>(count);
  }

  ssize_t write(const char* ptr, size_t size) override {
    std::size_t sent = 0;
    while (sent < size) {
      if (wait_for(fd_, POLLOUT, limits_.write_timeout) <= 0) return -1;
      const ssize_t n = ::send(fd_, ptr + sent, size - sent, MSG_NOSIGNAL);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return -1;
      sent += static_cast<std::size_t>(n);
    }
    return static_cast<ssize_t>(size);
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    ip = connection_.remote_ip;
    port = connection_.remote_port;
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    ip = connection_.local_ip;
    port = connection_.local_port;
  }
  socket_t socket() const override { return fd_; }

 private:
  ConnectionManager::Connection& connection_;
  const ConnectionLimits& limits_;
  int fd_;
  RequestFraming framing_;
};

// The whole answer to a connection refused by the manager itself, sent without a worker.
std::string canned_answer(int status) {
  const bool busy = status == 503;
  const api::Response problem =
      busy ? api::problem_response(503, "Service Unavailable",
                                   "every worker is busy or too many connections are open; retry "
                                   "after the time in Retry-After",
                                   "", "")
           : api::problem_response(408, "Request Timeout",
                                   "the request's headers did not arrive in time", "", "");
  std::string head = "HTTP/1.1 " + std::to_string(status) +
                     (busy ? " Service Unavailable\r\n" : " Request Timeout\r\n") +
                     "Content-Type: " + problem.content_type + "\r\n" +
                     (busy ? "Retry-After: 1\r\n" : "") + "Connection: close\r\n" +
                     "Content-Length: " + std::to_string(problem.body.size()) + "\r\n\r\n";
  return head + problem.body;
}

}  // namespace

bool client_hung_up() {
  if (serving_fd < 0) return false;
  pollfd entry{serving_fd, POLLRDHUP, 0};
  return ::poll(&entry, 1, 0) > 0 && (entry.revents & (POLLRDHUP | POLLHUP | POLLERR)) != 0;
}

ConnectionManager::ConnectionManager(ConnectionLimits limits, ServeRequest serve)
    : limits_(limits), serve_request_(std::move(serve)) {
  epoll_fd_ = epoll_create1(EPOLL_CLOEXEC);
  wake_fd_ = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  epoll_event wake{};
  wake.events = EPOLLIN;
  wake.data.u64 = 0;  // connection ids start at 1
  epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, wake_fd_, &wake);
  events_ = std::thread([this] { run_events(); });
}

ConnectionManager::~ConnectionManager() {
  stop();
  ::close(epoll_fd_);
  ::close(wake_fd_);
}

ConnectionCounts ConnectionManager::counts() const {
  const std::lock_guard lock(mutex_);
  return {.open = connections_.size(),
          .workers = workers_,
          .busy = serving_,
          .refused = refused_,
          .timed_out = timed_out_};
}

void ConnectionManager::adopt(int fd) {
  const int yes = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);
  auto connection = std::make_unique<Connection>();
  connection->fd = fd;
  connection->idle_since = Clock::now();
  address_of(fd, true, connection->remote_ip, connection->remote_port);
  address_of(fd, false, connection->local_ip, connection->local_port);
  const std::lock_guard lock(mutex_);
  if (stopping_) {
    ::close(fd);
    return;
  }
  connection->id = ++last_id_;
  Connection& adopted = *connection;
  const bool too_many = connections_.size() >= limits_.max_connections;
  connections_.emplace(adopted.id, std::move(connection));
  epoll_event event{};
  event.events = EPOLLIN | EPOLLRDHUP | EPOLLET;
  event.data.u64 = adopted.id;
  if (epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, fd, &event) != 0) {
    close_locked(adopted);
    return;
  }
  if (too_many) refuse(adopted, 503);
}

void ConnectionManager::run_events() {
  std::array<epoll_event, kMaxEvents> events{};
  auto next_tick = Clock::now() + kTick;
  while (true) {
    const int n = epoll_wait(epoll_fd_, events.data(), static_cast<int>(events.size()),
                             static_cast<int>(kTick.count()));
    const std::lock_guard lock(mutex_);
    if (stopping_) return;
    for (int i = 0; i < n; ++i) {
      // Copied out: epoll_event is packed, so its 64-bit field is not aligned for a reference.
      const std::uint64_t id = events[static_cast<std::size_t>(i)].data.u64;
      const auto found = connections_.find(id);
      if (found != connections_.end()) on_readable(*found->second);
    }
    if (Clock::now() >= next_tick) {
      expire_idle();
      next_tick = Clock::now() + kTick;
    }
  }
}

// Called with the mutex held. Edge-triggered: an event means new bytes (or a hang-up) arrived.
void ConnectionManager::on_readable(Connection& connection) {
  if (connection.state == Connection::State::kBusy) return;  // its worker reads it
  if (connection.state == Connection::State::kClosing) {
    char discard[kReadBytes];
    ssize_t n = 0;
    while ((n = ::recv(connection.fd, discard, sizeof discard, MSG_DONTWAIT)) > 0) {
    }
    if (n == 0 || (errno != EAGAIN && errno != EINTR)) close_locked(connection);
    return;
  }
  switch (peek_header_block(connection.fd, connection.unread())) {
    case Arrived::kNothing:
      return;
    case Arrived::kError:
      close_locked(connection);
      return;
    case Arrived::kEnd:  // the client closed its end: what it left is served, an idle one closes
      if (connection.unread().empty()) {
        close_locked(connection);
      } else {
        dispatch(connection);
      }
      return;
    case Arrived::kHeaderBlock:
      dispatch(connection);
      return;
    case Arrived::kPartial:
      if (!connection.header_started) connection.header_started = Clock::now();
      return;
  }
}

void ConnectionManager::expire_idle() {
  const auto now = Clock::now();
  while (!ready_.empty() && now - ready_.front()->queued_at > limits_.queue_timeout) {
    Connection& waited = *ready_.front();
    ready_.pop_front();
    --serving_;
    waited.state = Connection::State::kIdle;
    refuse(waited, 503);
  }
  std::vector<Connection*> expired;
  for (const auto& [id, connection] : connections_) {
    const bool idle = connection->state == Connection::State::kIdle;
    const bool slow_headers = idle && connection->header_started &&
                              now - *connection->header_started > limits_.header_timeout;
    const bool unused = idle && !connection->header_started &&
                        now - connection->idle_since > limits_.keep_alive_timeout;
    const bool drained = connection->state == Connection::State::kClosing &&
                         now - connection->idle_since > kDrainTime;
    if (slow_headers || unused || drained) expired.push_back(connection.get());
  }
  for (Connection* connection : expired) {
    if (connection->state == Connection::State::kIdle && connection->header_started) {
      refuse(*connection, 408);
    } else {
      close_locked(*connection);
    }
  }
}

// The connection waits for a worker, starting one if there is room; one that waits longer than
// queue_timeout (every worker held, by event streams or slow bodies) is refused by expire_idle.
void ConnectionManager::dispatch(Connection& connection) {
  connection.state = Connection::State::kBusy;
  ++serving_;
  connection.header_started.reset();
  connection.queued_at = Clock::now();
  watch(connection, false);
  ready_.push_back(&connection);
  if (ready_.size() <= idle_workers_) {
    work_.notify_one();
  } else if (workers_ < limits_.max_workers) {
    ++workers_;
    std::thread([this] { run_worker(); }).detach();
  }
}

void ConnectionManager::refuse(Connection& connection, int status) {
  static const std::string busy = canned_answer(503);
  static const std::string timeout = canned_answer(408);
  const std::string& answer = status == 503 ? busy : timeout;
  ++(status == 503 ? refused_ : timed_out_);
  // Small enough for any socket buffer: sent at once or not at all.
  if (::send(connection.fd, answer.data(), answer.size(), MSG_DONTWAIT | MSG_NOSIGNAL) < 0 ||
      ::shutdown(connection.fd, SHUT_WR) != 0) {
    close_locked(connection);
    return;
  }
  connection.state = Connection::State::kClosing;
  connection.idle_since = Clock::now();
  watch(connection, true);
}

void ConnectionManager::close_locked(Connection& connection) {
  if (connection.state == Connection::State::kBusy) --serving_;
  epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, connection.fd, nullptr);
  ::close(connection.fd);
  connections_.erase(connection.id);  // destroys the connection
}

// Arms the connection's edge-triggered read event, or disarms it while a worker holds it. Arming
// reports bytes that arrived meanwhile at once.
void ConnectionManager::watch(Connection& connection, bool readable) {
  epoll_event event{};
  event.events = readable ? EPOLLIN | EPOLLRDHUP | EPOLLET : 0;
  event.data.u64 = connection.id;
  epoll_ctl(epoll_fd_, EPOLL_CTL_MOD, connection.fd, &event);
}

void ConnectionManager::run_worker() {
  std::unique_lock lock(mutex_);
  while (true) {
    if (ready_.empty()) {
      if (stopping_) break;
      ++idle_workers_;
      const bool woken =
          work_.wait_for(lock, kWorkerIdleExit, [this] { return !ready_.empty() || stopping_; });
      --idle_workers_;
      if (!woken) break;
      continue;
    }
    Connection* connection = ready_.front();
    ready_.pop_front();
    lock.unlock();
    serve(*connection);
    lock.lock();
  }
  --workers_;
  workers_done_.notify_all();
}

// On a worker: requests one after another while the next is already there, then back to epoll.
void ConnectionManager::serve(Connection& connection) {
  ConnectionStream stream(connection, limits_);
  while (true) {
    bool close_now = false;
    {
      const std::lock_guard lock(mutex_);
      close_now = stopping_;
    }
    bool closed = false;
    stream.begin_request();
    serving_fd = connection.fd;
    const bool served = serve_request_(stream, close_now, closed);
    serving_fd = -1;
    if (!served || closed || close_now) break;
    if (header_block_complete(connection.unread())) continue;
    bool linger = false;
    {
      const std::lock_guard lock(mutex_);
      linger = ready_.empty() && serving_ * 2 < limits_.max_workers;
    }
    if (linger && connection.unread().empty() &&
        wait_for(connection.fd, POLLIN, std::chrono::milliseconds(kLingerMs)) > 0 &&
        peek_header_block(connection.fd, {}) == Arrived::kHeaderBlock) {
      continue;
    }
    park(connection);
    return;
  }
  const std::lock_guard lock(mutex_);
  close_locked(connection);
}

void ConnectionManager::park(Connection& connection) {
  const std::lock_guard lock(mutex_);
  if (stopping_) {
    close_locked(connection);
    return;
  }
  connection.state = Connection::State::kIdle;
  --serving_;
  connection.idle_since = Clock::now();
  if (!connection.unread().empty()) connection.header_started = connection.idle_since;
  watch(connection, true);
}

void ConnectionManager::stop() {
  {
    std::unique_lock lock(mutex_);
    if (stopping_) return;
    stopping_ = true;
    std::vector<Connection*> unattended;
    for (const auto& [id, connection] : connections_) {
      if (connection->state != Connection::State::kBusy) unattended.push_back(connection.get());
    }
    for (Connection* connection : unattended) close_locked(*connection);
  }
  const std::uint64_t one = 1;
  [[maybe_unused]] const ssize_t written = ::write(wake_fd_, &one, sizeof one);
  events_.join();
  std::unique_lock lock(mutex_);
  work_.notify_all();
  workers_done_.wait(lock, [this] { return workers_ == 0; });
}

}  // namespace pedonav::server
