#pragma once

// A raw HTTP/1.1 client for the adversarial test: sends bytes exactly as given over a loopback TCP
// socket and reads one response (status line, headers, a body framed by Content-Length, chunked
// or the end of the connection), with a deadline, so that framing attacks can be written byte for
// byte and a server that never answers is seen as a hang rather than blocking the test.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace pedonav::testing {

struct RawResponse {
  enum class Outcome { kResponse, kTimeout, kClosedWithoutResponse, kConnectFailed, kUnparsable };
  Outcome outcome = Outcome::kConnectFailed;
  int status = 0;
  std::vector<std::pair<std::string, std::string>> headers;  // names lower-cased
  std::string body;
  bool closed_after = false;  // the server closed the connection after the response
  std::string extra;          // bytes that arrived after the response (a second response)

  std::optional<std::string> header(std::string_view lower_name) const {
    for (const auto& [name, value] : headers) {
      if (name == lower_name) return value;
    }
    return std::nullopt;
  }
};

struct RawOptions {
  std::chrono::milliseconds timeout{8000};  // for the whole exchange
  std::chrono::milliseconds close_wait{0};  // then wait this long for the server to close
};

namespace raw_detail {

inline std::string lower(std::string text) {
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return text;
}

inline std::string trim(std::string_view text) {
  const std::size_t first = text.find_first_not_of(" \t");
  if (first == std::string_view::npos) return "";
  const std::size_t last = text.find_last_not_of(" \t");
  return std::string(text.substr(first, last - first + 1));
}

enum class Parse { kNeedMore, kDone, kBad };

// Parses one response from the front of `buffer`; on kDone, `used` is its length in bytes.
inline Parse parse_response(const std::string& buffer, bool eof, RawResponse& out,
                            std::size_t& used) {
  std::size_t start = 0;
  for (;;) {
    const std::size_t head_end = buffer.find("\r\n\r\n", start);
    if (head_end == std::string::npos) return eof ? Parse::kBad : Parse::kNeedMore;
    const std::string_view head(buffer.data() + start, head_end - start);
    const std::size_t line_end = head.find("\r\n");
    const std::string_view status_line = head.substr(0, line_end);
    if (!status_line.starts_with("HTTP/1.") || status_line.size() < 12) return Parse::kBad;
    out.status = std::atoi(std::string(status_line.substr(9, 3)).c_str());
    out.headers.clear();
    std::size_t at = line_end == std::string_view::npos ? head.size() : line_end + 2;
    while (at < head.size()) {
      std::size_t next = head.find("\r\n", at);
      if (next == std::string_view::npos) next = head.size();
      const std::string_view line = head.substr(at, next - at);
      const std::size_t colon = line.find(':');
      if (colon == std::string_view::npos) return Parse::kBad;
      out.headers.emplace_back(lower(std::string(line.substr(0, colon))),
                               trim(line.substr(colon + 1)));
      at = next + 2;
    }
    const std::size_t body_start = head_end + 4;
    if (out.status >= 100 && out.status < 200) {  // interim (100 Continue): the final one follows
      start = body_start;
      continue;
    }
    if (out.status == 204 || out.status == 304) {
      used = body_start;
      return Parse::kDone;
    }
    if (lower(out.header("transfer-encoding").value_or("")).find("chunked") != std::string::npos) {
      out.body.clear();
      std::size_t pos = body_start;
      for (;;) {
        const std::size_t size_end = buffer.find("\r\n", pos);
        if (size_end == std::string::npos) return eof ? Parse::kBad : Parse::kNeedMore;
        const std::size_t size = std::stoul(buffer.substr(pos, size_end - pos), nullptr, 16);
        if (size == 0) {
          const std::size_t trailer_end = buffer.find("\r\n", size_end + 2);
          if (trailer_end == std::string::npos) return eof ? Parse::kBad : Parse::kNeedMore;
          used = trailer_end + 2;
          return Parse::kDone;
        }
        if (buffer.size() < size_end + 2 + size + 2) return eof ? Parse::kBad : Parse::kNeedMore;
        out.body.append(buffer, size_end + 2, size);
        pos = size_end + 2 + size + 2;
      }
    }
    if (const std::optional<std::string> length = out.header("content-length")) {
      const std::size_t n = std::stoul(*length);
      if (buffer.size() < body_start + n) return eof ? Parse::kBad : Parse::kNeedMore;
      out.body = buffer.substr(body_start, n);
      used = body_start + n;
      return Parse::kDone;
    }
    if (!eof) return Parse::kNeedMore;  // the body ends with the connection
    out.body = buffer.substr(body_start);
    used = buffer.size();
    return Parse::kDone;
  }
}

inline Parse parse_or_bad(const std::string& buffer, bool eof, RawResponse& out,
                          std::size_t& used) {
  try {
    return parse_response(buffer, eof, out, used);
  } catch (const std::exception&) {  // a length or chunk size that is not a number
    return Parse::kBad;
  }
}

}  // namespace raw_detail

// Sends `request` to 127.0.0.1:port and reads one response. Sending stops early when the server
// answers or closes (a server may reject a large body before reading it all).
inline RawResponse raw_exchange(int port, std::string_view request,
                                const RawOptions& options = {}) {
  RawResponse response;
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return response;
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0) {
    ::close(fd);
    return response;
  }
  const auto deadline = std::chrono::steady_clock::now() + options.timeout;
  const auto remaining_ms = [&deadline] {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    return static_cast<int>(std::max<std::int64_t>(0, left.count()));
  };
  std::size_t sent = 0;
  bool sending = !request.empty();
  bool eof = false;
  std::string buffer;
  std::size_t used = 0;
  raw_detail::Parse state = raw_detail::Parse::kNeedMore;
  char chunk[65536];
  while (state == raw_detail::Parse::kNeedMore && !eof) {
    pollfd poll_fd{fd, static_cast<short>(POLLIN | (sending ? POLLOUT : 0)), 0};
    const int ready = ::poll(&poll_fd, 1, remaining_ms());
    if (ready <= 0) break;  // the deadline passed
    if ((poll_fd.revents & (POLLIN | POLLHUP | POLLERR)) != 0) {
      const ssize_t n = ::recv(fd, chunk, sizeof chunk, 0);
      if (n <= 0) {
        eof = true;
      } else {
        buffer.append(chunk, static_cast<std::size_t>(n));
      }
      state = raw_detail::parse_or_bad(buffer, eof, response, used);
      sending = false;  // the server has answered (or given up): stop sending
      continue;
    }
    if ((poll_fd.revents & POLLOUT) != 0) {
      const ssize_t n = ::send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
      if (n < 0 && errno != EAGAIN && errno != EINTR) sending = false;
      if (n > 0) sent += static_cast<std::size_t>(n);
      if (sent == request.size()) sending = false;
    }
  }
  if (state == raw_detail::Parse::kNeedMore && eof) {
    state = raw_detail::parse_or_bad(buffer, true, response, used);
  }
  if (state == raw_detail::Parse::kDone) {
    response.outcome = RawResponse::Outcome::kResponse;
    response.extra = buffer.substr(used);
    const auto wait_until = std::chrono::steady_clock::now() + options.close_wait;
    while (!eof && options.close_wait.count() > 0) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          wait_until - std::chrono::steady_clock::now());
      if (left.count() <= 0) break;
      pollfd poll_fd{fd, POLLIN, 0};
      if (::poll(&poll_fd, 1, static_cast<int>(left.count())) <= 0) break;
      const ssize_t n = ::recv(fd, chunk, sizeof chunk, 0);
      if (n <= 0) {
        eof = true;
      } else {
        response.extra.append(chunk, static_cast<std::size_t>(n));
      }
    }
    response.closed_after = eof;
  } else if (state == raw_detail::Parse::kBad) {
    response.outcome = buffer.empty() ? RawResponse::Outcome::kClosedWithoutResponse
                                      : RawResponse::Outcome::kUnparsable;
    response.body = buffer.substr(0, 200);
  } else {
    response.outcome = RawResponse::Outcome::kTimeout;
  }
  ::close(fd);
  return response;
}

}  // namespace pedonav::testing
