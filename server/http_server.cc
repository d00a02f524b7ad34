#include "server/http_server.h"

#include <httplib.h>
#include <sys/socket.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <utility>

#include "api/problem.h"
#include "formats/utf8.h"
#include "server/connection_manager.h"

namespace pedonav::server {
namespace {

ConnectionLimits connection_limits(const ServeConfig& config) {
  return {.max_workers = config.threads,
          .max_connections = config.max_connections,
          .keep_alive_timeout = std::chrono::seconds(config.keep_alive_timeout_s),
          .header_timeout = std::chrono::seconds(config.header_timeout_s),
          .read_timeout = std::chrono::seconds(config.read_timeout_s),
          .write_timeout = std::chrono::seconds(5)};
}

std::string lower(std::string text) {
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return text;
}

void write_problem(httplib::Response& res, int status, const std::string& title,
                   const std::string& detail, const std::string& path) {
  const api::Response problem = api::problem_response(status, title, detail, "", path);
  res.status = status;
  res.set_content(problem.body, problem.content_type.c_str());
}

// cpp-httplib 0.11.4 keeps a connection open whatever the response's Connection header says.
// A body served by a provider that reports failure after writing it in full makes httplib end the
// connection once the response is out: the client reads a complete answer, then the close. Used
// whenever the bytes after a request cannot be trusted to start the next one.
void answer_and_close(httplib::Response& res, const api::Response& answer) {
  res.status = answer.status;
  res.set_header("Connection", "close");
  res.set_content_provider(
      answer.body.size(), answer.content_type,
      [body = answer.body](std::size_t offset, std::size_t size, httplib::DataSink& sink) {
        sink.write(body.data() + offset, size);
        return false;
      });
}

// What a status cpp-httplib answers by itself means (a request line or header it cannot parse, a
// URI beyond its 8 KB limit, a method it does not know), so that those answers are problem+json
// as well: {title, detail}.
std::pair<std::string, std::string> status_text(int status) {
  switch (status) {
    case 400:
      return {"Bad Request",
              "the request line or a header could not be parsed, or the method is "
              "not one pedonav serves"};
    case 404:
      return {"Not Found", "no resource here"};
    case 413:
      return {"Content Too Large", "the body exceeds the limit"};
    case 414:
      return {"URI Too Long", "the request line exceeds 8192 bytes"};
    case 416:
      return {"Range Not Satisfiable", "the Range header cannot be served"};
    default:
      if (status < 500) return {"Bad Request", "the request was refused"};
      return {"Internal Server Error", "internal error"};
  }
}

void log_access(const httplib::Request& req, int status, std::size_t bytes, double ms,
                const std::string& session_id) {
  nlohmann::json line = {
      {"method", req.method}, {"path", req.path}, {"status", status}, {"bytes", bytes}};
  if (ms >= 0.0) line["ms"] = std::round(ms * 1e3) / 1e3;
  if (!session_id.empty()) line["session"] = session_id;
  std::fprintf(stderr, "%s\n", formats::to_json_text(line).c_str());
}

bool is_upload(const httplib::Request& req) { return req.path.ends_with("/recording"); }

bool is_token_char(unsigned char c) {  // RFC 9110 §5.6.2 tchar
  return std::isalnum(c) ||
         std::string_view("!#$%&'*+-.^_`|~").find(static_cast<char>(c)) != std::string_view::npos;
}

bool is_clean_header(const std::string& name, const std::string& value) {
  if (name.empty()) return false;
  for (const char c : name) {
    if (!is_token_char(static_cast<unsigned char>(c))) return false;
  }
  for (const char c : value) {
    const auto byte = static_cast<unsigned char>(c);
    if ((byte < 0x20 && byte != '\t') || byte == 0x7f) return false;
  }
  return true;
}

constexpr std::size_t kMaxHeaders = 100;
// cpp-httplib 0.11.4 adds REMOTE_ADDR, REMOTE_PORT, LOCAL_ADDR and LOCAL_PORT to every request's
// headers before pedonav sees them: the limit counts the client's fields alone.
constexpr std::size_t kHeadersAddedByHttplib = 4;
// A body over its limit is still read, and discarded, for this much more before the connection is
// closed: a client that is still sending when it is refused would otherwise get a reset (TCP's
// answer to a close with unread data) instead of the 413.
constexpr std::size_t kDrainBytes = 8u << 20;
constexpr std::size_t kMaxMultipartBoundary = 70;  // RFC 2046 §5.1.1

// Why a request is refused before its body is read, as a problem+json answer, or nullopt.
// Framing must be unambiguous (RFC 9112 §6.3): one Content-Length of decimal digits, or
// Transfer-Encoding exactly "chunked", never both; a proxy in front of pedonav that read an
// ambiguous request another way could smuggle a second request inside the body. Headers must
// be well-formed, Host given once, the body's coding one pedonav inflates, and its declared
// length within the limit. The body is left unread, so the connection is closed after.
std::optional<api::Response> header_problem(const httplib::Request& req, std::size_t limit) {
  const auto refuse = [](int status, const std::string& title, const std::string& detail) {
    return api::problem_response(status, title, detail, "", "");
  };
  if (req.headers.size() > kMaxHeaders + kHeadersAddedByHttplib) {
    return refuse(431, "Request Header Fields Too Large",
                  "more than " + std::to_string(kMaxHeaders) + " header fields");
  }
  for (const auto& [name, value] : req.headers) {
    if (!is_clean_header(name, value)) {
      return refuse(400, "Bad Request",
                    "a header field name is not a token, or a value holds a control character");
    }
  }
  for (const char* name : {"Host", "Authorization", "Content-Type", "Content-Encoding", "Expect"}) {
    if (req.get_header_value_count(name) > 1) {
      return refuse(400, "Bad Request", std::string("more than one ") + name + " header");
    }
  }
  if (req.version == "HTTP/1.1" && !req.has_header("Host")) {
    return refuse(400, "Bad Request", "an HTTP/1.1 request needs a Host header");
  }
  if (req.has_header("Expect") && lower(req.get_header_value("Expect")) != "100-continue") {
    return refuse(417, "Expectation Failed", "the only expectation served is 100-continue");
  }
  const std::size_t lengths = req.get_header_value_count("Content-Length");
  const std::size_t encodings = req.get_header_value_count("Transfer-Encoding");
  const auto ambiguous = [&](const std::string& why) {
    return refuse(400, "Bad Request", "ambiguous message framing: " + why);
  };
  if (lengths > 1) return ambiguous("more than one Content-Length header");
  if (encodings > 1) return ambiguous("more than one Transfer-Encoding header");
  if (lengths == 1 && encodings == 1) return ambiguous("both Content-Length and Transfer-Encoding");
  if (encodings == 1 && lower(req.get_header_value("Transfer-Encoding")) != "chunked") {
    return ambiguous("Transfer-Encoding other than chunked");
  }
  if (lengths == 1) {
    const std::string length = req.get_header_value("Content-Length");
    if (length.empty() || length.size() > 19 ||
        length.find_first_not_of("0123456789") != std::string::npos) {
      return ambiguous("Content-Length is not a decimal number");
    }
    if (std::stoull(length) > limit + kDrainBytes) {
      return refuse(413, "Content Too Large",
                    "the body exceeds " + std::to_string(limit) + " bytes");
    }
  }
  if (req.has_header("Content-Encoding")) {
    const std::string coding = lower(req.get_header_value("Content-Encoding"));
    if (coding != "gzip" && coding != "deflate" && coding != "identity") {
      return refuse(415, "Unsupported Media Type",
                    "Content-Encoding " + coding + ": expected gzip, deflate or identity");
    }
  }
  const std::string type = req.get_header_value("Content-Type");
  if (req.is_multipart_form_data() && !is_upload(req)) {
    return refuse(415, "Unsupported Media Type",
                  "multipart/form-data is taken only by POST /v1/sessions/{id}/recording");
  }
  if (const std::size_t at = lower(type).find("boundary="); at != std::string::npos) {
    std::string boundary = type.substr(at + 9, type.find(';', at) - at - 9);
    if (boundary.size() >= 2 && boundary.front() == '"') boundary = boundary.substr(1);
    if (!boundary.empty() && boundary.back() == '"') boundary.pop_back();
    if (boundary.empty() || boundary.size() > kMaxMultipartBoundary) {
      return refuse(400, "Bad Request", "a multipart boundary is 1 to 70 characters");
    }
  }
  return std::nullopt;
}

// A path that is not UTF-8 would be echoed into JSON and logs; one with a NUL or another control
// byte is cut short by the C file API (/index.html%00.js served index.html as JavaScript).
bool is_clean_path(const std::string& path) {
  for (const char c : path) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte < 0x20 || byte == 0x7f) return false;
  }
  return formats::is_valid_utf8(path);
}

// Reads the body through the ContentReader, counting bytes as they arrive (after gzip inflation,
// and for chunked bodies, where httplib's own payload limit does not apply).
enum class BodyStatus { kOk, kTooLarge, kUnreadable };

BodyStatus read_body(const httplib::Request& req, const httplib::ContentReader& reader,
                     std::size_t limit, api::Request& out) {
  std::size_t total = 0;
  bool too_large = false;
  const auto count = [&](std::size_t n) {
    total += n;
    too_large = too_large || total > limit;
    return total <= limit + kDrainBytes;
  };
  // The declared length, when neither chunked nor compressed: the body (or an upload's first part)
  // is given that room at once rather than grown by doubling from httplib's 4 KB reads.
  std::size_t room_bytes = 0;
  if (!req.has_header("Content-Encoding")) {
    const std::string length = req.get_header_value("Content-Length");
    std::from_chars(length.data(), length.data() + length.size(), room_bytes);
  }
  room_bytes = std::min(room_bytes, limit);
  bool ok = false;
  if (req.is_multipart_form_data() && is_upload(req)) {
    // The parts the upload handler reads are kept by name as they arrive, for the importers to
    // read as bytes (others are counted, not kept); the count bounds them all together to the
    // limit. A 200 MB upload peaked at 212 MB RSS with the first part's room given at once, 270 MB
    // grown by doubling; after the first, a part grows by doubling, never past the limit.
    std::string* part = nullptr;
    ok = reader(
        [&](const httplib::MultipartFormData& header) {
          part = nullptr;
          if (header.name != "recording" && header.name != "accelerometer" &&
              header.name != "gyroscope") {
            return true;
          }
          part = &out.files[header.name].content;
          part->clear();
          part->reserve(std::exchange(room_bytes, 0));
          return true;
        },
        [&](const char* data, std::size_t length) {
          if (!count(length)) return false;
          if (part == nullptr || too_large) return true;
          if (part->size() + length > part->capacity()) {
            // A fresh string of exactly this capacity: reserve() on the part itself may double.
            std::string grown;
            grown.reserve(std::max(part->size() + length, std::min(2 * part->capacity(), limit)));
            grown.append(*part);
            part->swap(grown);
          }
          part->append(data, length);
          return true;
        });
  } else {
    // Not held to the upload slots: only as much room as a large batch needs is given unseen.
    constexpr std::size_t kMaxBodyReserveBytes = 256u << 10;
    out.body.reserve(std::min(room_bytes, kMaxBodyReserveBytes));
    ok = reader([&](const char* data, std::size_t length) {
      if (!count(length)) return false;
      if (!too_large) out.body.append(data, length);
      return true;
    });
  }
  if (too_large) return BodyStatus::kTooLarge;
  return ok ? BodyStatus::kOk : BodyStatus::kUnreadable;
}

// One of at most `most` uploads held in memory at once, for as long as it lives; taken() is false
// when all are in use (or none was asked for: `count` null).
class UploadSlot {
 public:
  UploadSlot(std::atomic<std::size_t>* count, std::size_t most) {
    if (count == nullptr) return;
    std::size_t held = count->load();
    while (held < most && !count->compare_exchange_weak(held, held + 1)) {
    }
    if (held < most) count_ = count;
  }
  ~UploadSlot() {
    if (count_ != nullptr) count_->fetch_sub(1);
  }
  UploadSlot(const UploadSlot&) = delete;
  UploadSlot& operator=(const UploadSlot&) = delete;
  bool taken() const { return count_ != nullptr; }

 private:
  std::atomic<std::size_t>* count_ = nullptr;
};

api::Request to_api_request(const httplib::Request& req) {
  api::Request request;
  request.method = req.method;
  request.path = req.path;
  for (const auto& [name, value] : req.params) request.query.emplace(name, value);
  for (const auto& [name, value] : req.headers) request.headers.emplace(lower(name), value);
  const std::string content_type = req.get_header_value("Content-Type");
  request.content_type = lower(content_type.substr(0, content_type.find(';')));
  while (!request.content_type.empty() && request.content_type.back() == ' ') {
    request.content_type.pop_back();
  }
  return request;
}

}  // namespace

api::EventStreamSettings event_stream_settings(const ServeConfig& config) {
  return {.max_streams =
              std::max<std::size_t>(1, std::min(config.max_event_streams, config.threads / 2)),
          .max_streams_per_key = config.max_event_streams_per_key,
          .max_streams_per_ticket = config.max_event_streams_per_ticket};
}

// cpp-httplib's accept loop, with the connections it accepts held by a ConnectionManager instead of
// one pool thread each: the accept loop hands each socket to an "inline" task queue that gives it
// to the manager, whose workers call back into httplib's request parser and router.
class ManagedServer final : public httplib::Server {
 public:
  explicit ManagedServer(const ConnectionLimits& limits)
      : connections_(limits, [this](httplib::Stream& stream, bool close, bool& closed) {
          return process_request(stream, close, closed, nullptr);
        }) {
    new_task_queue = [this] { return new AdoptingQueue(connections_); };
  }
  ConnectionCounts counts() const { return connections_.counts(); }

 private:
  class AdoptingQueue final : public httplib::TaskQueue {
   public:
    explicit AdoptingQueue(ConnectionManager& connections) : connections_(connections) {}
    void enqueue(std::function<void()> adopt) override { adopt(); }
    void shutdown() override { connections_.stop(); }

   private:
    ConnectionManager& connections_;
  };

  bool process_and_close_socket(socket_t sock) override {
    connections_.adopt(sock);
    return true;
  }

  ConnectionManager connections_;
};

// Which body limit a request is held to: uploads have their own.
std::size_t HttpServer::body_limit(const httplib::Request& req) const {
  return is_upload(req) ? config_.max_upload_bytes : config_.max_body_bytes;
}

HttpServer::HttpServer(const ServeConfig& config, const api::Router& router, api::Metrics& metrics)
    : config_(config), router_(router), metrics_(metrics) {
  if (!config.tls_cert.empty()) {
    server_ = std::make_unique<httplib::SSLServer>(config.tls_cert.c_str(), config.tls_key.c_str());
  } else {
    auto managed = std::make_unique<ManagedServer>(connection_limits(config));
    managed_ = managed.get();
    server_ = std::move(managed);
  }
  configure_transport();
  install_guards();
  mount_web();
  mount_api();
  if (managed_ != nullptr) {
    metrics_.set_connection_gauges([managed = managed_] {
      const ConnectionCounts counts = managed->counts();
      return api::ConnectionGauges{.open = counts.open,
                                   .workers = counts.workers,
                                   .busy = counts.busy,
                                   .refused = counts.refused,
                                   .timed_out = counts.timed_out};
    });
  }
}

void HttpServer::configure_transport() {
  if (managed_ == nullptr) {  // TLS: httplib's own pool, a thread per connection
    const std::size_t threads = config_.threads;
    server_->new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  }
  server_->set_tcp_nodelay(true);  // without it keep-alive POSTs stall ~44 ms each
  server_->set_keep_alive_timeout(config_.keep_alive_timeout_s);
  server_->set_keep_alive_max_count(1'000'000);  // a phone keeps its connection for the session
  server_->set_read_timeout(config_.read_timeout_s);
  server_->set_payload_max_length(std::max(config_.max_body_bytes, config_.max_upload_bytes) +
                                  kDrainBytes);
  // SO_REUSEADDR only (httplib's default adds SO_REUSEPORT): a second server on the same port
  // must fail to bind, not share the socket and split the sessions' batches between processes.
  server_->set_socket_options([this](int socket) {
    const int yes = 1;
    setsockopt(socket, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    listen_fd_ = socket;
  });
}

// Before the static files and before any body is read: malformed headers, ambiguous framing and
// paths that are not clean text are refused here. Errors cpp-httplib answers itself, and anything
// that escapes a handler, go out as problem+json.
void HttpServer::install_guards() {
  server_->set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    if (const std::optional<api::Response> problem = header_problem(req, body_limit(req))) {
      answer_and_close(res, *problem);
      return httplib::Server::HandlerResponse::Handled;
    }
    if (!is_clean_path(req.path)) {
      // A client sending such a path is not one whose next bytes can be trusted either.
      answer_and_close(
          res, api::problem_response(400, "Bad Request",
                                     "the path is not valid UTF-8 or contains a control character",
                                     "", ""));
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  // Answers cpp-httplib writes by itself (400 for a request line it cannot parse, 414, an
  // unknown method) come without a body; they get the same problem+json as every other error.
  server_->set_error_handler(
      httplib::Server::HandlerWithResponse([](const httplib::Request& req, httplib::Response& res) {
        if (!res.body.empty() || res.content_provider_) {
          return httplib::Server::HandlerResponse::Unhandled;
        }
        // What httplib could not parse leaves the connection in an unknown state: close it.
        const auto [title, detail] = status_text(res.status);
        answer_and_close(res, api::problem_response(res.status, title, detail, "",
                                                    is_clean_path(req.path) ? req.path : ""));
        return httplib::Server::HandlerResponse::Handled;
      }));
  server_->set_exception_handler(
      [](const httplib::Request& req, httplib::Response& res, std::exception_ptr exception) {
        try {
          if (exception) std::rethrow_exception(exception);
        } catch (const std::exception& e) {
          std::fprintf(stderr, "internal error on %s %s: %s\n", req.method.c_str(),
                       req.path.c_str(), e.what());
        } catch (...) {
          std::fprintf(stderr, "internal error on %s %s\n", req.method.c_str(), req.path.c_str());
        }
        write_problem(res, 500, "Internal Server Error", "internal error", req.path);
      });
}

void HttpServer::mount_web() {
  std::error_code error;
  if (!config_.web.empty() && std::filesystem::is_directory(config_.web, error)) {
    server_->set_mount_point("/", config_.web);
    // The mount serves files by path only: the phone recorder's short address redirects.
    server_->Get("/record", [](const httplib::Request&, httplib::Response& res) {
      res.set_redirect("/record.html");
    });
    server_->set_file_request_handler([this](const httplib::Request& req, httplib::Response& res) {
      if (config_.access_log) log_access(req, res.status, res.body.size(), -1.0, "");
    });
  }
}

void HttpServer::mount_api() {
  const std::string any = ".*";
  const auto without_body = [this](const httplib::Request& req, httplib::Response& res) {
    serve(req, res, nullptr);
  };
  server_->Get(any, without_body);
  server_->Options(any, without_body);  // the router answers 405 with Allow, or 404
  const auto with_body = [this](const httplib::Request& req, httplib::Response& res,
                                const httplib::ContentReader& reader) { serve(req, res, &reader); };
  server_->Post(any, with_body);
  server_->Put(any, with_body);
  server_->Patch(any, with_body);
  server_->Delete(any, with_body);
}

void HttpServer::serve(const httplib::Request& req, httplib::Response& res,
                       const httplib::ContentReader* reader) {
  const auto start = std::chrono::steady_clock::now();
  api::Request request = to_api_request(req);
  std::string route;
  api::Response response;
  const std::size_t limit = body_limit(req);
  // Without Content-Length or Transfer-Encoding a request has no body (RFC 9112 §6.3), as when
  // `curl -X POST URL` ends a session; cpp-httplib 0.11.4 would try to read one and fail.
  const bool has_body = req.has_header("Content-Length") || req.has_header("Transfer-Encoding");
  const bool upload = reader != nullptr && has_body && is_upload(req);
  std::optional<api::Response> refused = upload ? router_.unauthorized(request) : std::nullopt;
  // Each upload in progress holds up to --max-upload-bytes in memory: at most 1 GiB of them.
  const std::size_t most_uploads = std::max<std::size_t>(1, (std::size_t{1} << 30) / limit);
  const UploadSlot slot(upload && !refused ? &uploads_in_memory_ : nullptr, most_uploads);
  if (upload && !refused && !slot.taken()) {
    refused = api::problem_response(
        503, "Service Unavailable",
        std::to_string(most_uploads) + " uploads are being read; retry in a few seconds", "",
        req.path);
    refused->headers.emplace_back("Retry-After", "5");
  }
  const BodyStatus body = reader != nullptr && has_body && !refused
                              ? read_body(req, *reader, limit, request)
                              : BodyStatus::kOk;
  if (refused) {
    response = std::move(*refused);
  } else if (body == BodyStatus::kTooLarge) {
    response =
        api::problem_response(413, "Content Too Large",
                              "the body exceeds " + std::to_string(limit) + " bytes", "", req.path);
  } else if (body == BodyStatus::kUnreadable) {
    response = api::problem_response(
        res.status == 413 ? 413 : 400, res.status == 413 ? "Content Too Large" : "Bad Request",
        "the body could not be read (length, chunking or compression)", "", req.path);
  } else {
    response = router_.handle(std::move(request), &route);
  }

  res.status = response.status;
  std::size_t body_bytes = response.body.size();
  for (const auto& [name, value] : response.headers) res.set_header(name, value);
  if (response.stream) {
    res.set_chunked_content_provider(
        response.content_type, [stream = response.stream](std::size_t, httplib::DataSink& sink) {
          stream([&sink](std::string_view chunk) {
            if (chunk.empty()) return !client_hung_up();
            return sink.is_writable() && sink.write(chunk.data(), chunk.size());
          });
          sink.done();
          return true;
        });
  } else if (response.status >= 400 && (has_body || reader != nullptr)) {
    // Whether the whole body was read (a refused or broken one is not) is not known here: what
    // follows on the connection must not be taken for the next request.
    answer_and_close(res, response);
  } else if (!response.content_type.empty()) {
    // Moved rather than copied by set_content: a trajectory or a track page is up to megabytes.
    res.body = std::move(response.body);
    res.set_header("Content-Type", response.content_type);
  }

  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  metrics_.record_request(req.method, route, response.status, seconds);
  if (config_.access_log) {
    log_access(req, response.status, body_bytes, seconds * 1e3, response.session_id);
  }
}

HttpServer::~HttpServer() { metrics_.set_connection_gauges(nullptr); }

bool HttpServer::valid() const { return server_->is_valid(); }

// httplib listens with a backlog of 5: a burst of phones connecting at once would wait for SYN
// retransmits (1 s, 3 s, ...). Listening again on the bound socket raises it (Linux allows it).
int HttpServer::bind(const std::string& host, int port) {
  const int bound =
      port == 0 ? server_->bind_to_any_port(host) : (server_->bind_to_port(host, port) ? port : -1);
  if (bound > 0 && listen_fd_ >= 0) ::listen(listen_fd_, SOMAXCONN);
  return bound;
}

std::optional<ConnectionCounts> HttpServer::connection_counts() const {
  if (managed_ == nullptr) return std::nullopt;
  return managed_->counts();
}

bool HttpServer::listen() { return server_->listen_after_bind(); }

void HttpServer::stop() { server_->stop(); }

bool HttpServer::is_running() const { return server_->is_running(); }

}  // namespace pedonav::server
