#include "server/http_server.h"

#include <httplib.h>

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "api/problem.h"

namespace pedonav::server {
namespace {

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

// Reads the body through the ContentReader, counting bytes as they arrive (after gzip inflation,
// and for chunked bodies, where httplib's own payload limit does not apply).
enum class BodyStatus { kOk, kTooLarge, kUnreadable };

BodyStatus read_body(const httplib::Request& req, const httplib::ContentReader& reader,
                     std::size_t limit, api::Request& out) {
  std::size_t total = 0;
  bool too_large = false;
  const auto count = [&](std::size_t n) {
    total += n;
    too_large = total > limit;
    return !too_large;
  };
  bool ok = false;
  if (req.is_multipart_form_data()) {
    std::string* part = nullptr;
    ok = reader(
        [&](const httplib::MultipartFormData& file) {
          part = &out.files[file.name];
          return true;
        },
        [&](const char* data, std::size_t length) {
          if (!count(length)) return false;
          if (part != nullptr) part->append(data, length);
          return true;
        });
  } else {
    ok = reader([&](const char* data, std::size_t length) {
      if (!count(length)) return false;
      out.body.append(data, length);
      return true;
    });
  }
  if (too_large) return BodyStatus::kTooLarge;
  return ok ? BodyStatus::kOk : BodyStatus::kUnreadable;
}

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

HttpServer::HttpServer(const ServeConfig& config, const api::Router& router, api::Metrics& metrics)
    : config_(config), router_(router), metrics_(metrics) {
  if (!config.tls_cert.empty()) {
    server_ = std::make_unique<httplib::SSLServer>(config.tls_cert.c_str(), config.tls_key.c_str());
  } else {
    server_ = std::make_unique<httplib::Server>();
  }
  const std::size_t threads = config.threads;
  server_->new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  server_->set_tcp_nodelay(true);  // without it keep-alive POSTs stall ~44 ms each
  server_->set_keep_alive_timeout(config.keep_alive_timeout_s);
  server_->set_keep_alive_max_count(1'000'000);  // a phone keeps its connection for the session
  server_->set_read_timeout(30);
  server_->set_payload_max_length(std::max(config.max_body_bytes, config.max_upload_bytes));
  std::error_code error;
  if (!config.web.empty() && std::filesystem::is_directory(config.web, error)) {
    server_->set_mount_point("/", config.web);
    // The mount serves files by path only: the phone recorder's short address redirects.
    server_->Get("/record", [](const httplib::Request&, httplib::Response& res) {
      res.set_redirect("/record.html");
    });
    server_->set_file_request_handler([this](const httplib::Request& req, httplib::Response& res) {
      if (config_.access_log) {
        std::fprintf(stderr, "{\"method\":\"%s\",\"path\":\"%s\",\"status\":%d,\"bytes\":%zu}\n",
                     req.method.c_str(), req.path.c_str(), res.status, res.body.size());
      }
    });
  }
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

  const auto handle = [this](const httplib::Request& req, httplib::Response& res,
                             const httplib::ContentReader* reader) {
    const auto start = std::chrono::steady_clock::now();
    api::Request request = to_api_request(req);
    std::string route;
    api::Response response;
    const std::size_t limit =
        req.path.ends_with("/recording") ? config_.max_upload_bytes : config_.max_body_bytes;
    // Without Content-Length or Transfer-Encoding a request has no body (RFC 9112 §6.3), as when
    // `curl -X POST URL` ends a session; cpp-httplib 0.11.4 would try to read one and fail.
    const bool has_body = req.has_header("Content-Length") || req.has_header("Transfer-Encoding");
    const BodyStatus body =
        reader != nullptr && has_body ? read_body(req, *reader, limit, request) : BodyStatus::kOk;
    if (body == BodyStatus::kTooLarge) {
      response = api::problem_response(413, "Content Too Large",
                                       "the body exceeds " + std::to_string(limit) + " bytes", "",
                                       req.path);
      response.headers.emplace_back("Connection", "close");
    } else if (body == BodyStatus::kUnreadable) {
      response = api::problem_response(
          res.status == 413 ? 413 : 400, res.status == 413 ? "Content Too Large" : "Bad Request",
          "the body could not be read (length, chunking or compression)", "", req.path);
      response.headers.emplace_back("Connection", "close");
    } else {
      response = router_.handle(std::move(request), &route);
    }

    res.status = response.status;
    for (const auto& [name, value] : response.headers) res.set_header(name, value);
    if (response.stream) {
      res.set_chunked_content_provider(
          response.content_type, [stream = response.stream](std::size_t, httplib::DataSink& sink) {
            stream([&sink](std::string_view chunk) {
              return sink.is_writable() && sink.write(chunk.data(), chunk.size());
            });
            sink.done();
            return true;
          });
    } else if (!response.content_type.empty()) {
      res.set_content(response.body, response.content_type.c_str());
    }

    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    metrics_.record_request(req.method, route, response.status, seconds);
    if (config_.access_log) {
      std::fprintf(stderr,
                   "{\"method\":\"%s\",\"path\":\"%s\",\"status\":%d,\"bytes\":%zu,\"ms\":%.3f,"
                   "\"session\":\"%s\"}\n",
                   req.method.c_str(), req.path.c_str(), response.status, response.body.size(),
                   seconds * 1e3, response.session_id.c_str());
    }
  };
  const std::string any = ".*";
  server_->Get(any, [handle](const httplib::Request& req, httplib::Response& res) {
    handle(req, res, nullptr);
  });
  const auto with_body = [handle](const httplib::Request& req, httplib::Response& res,
                                  const httplib::ContentReader& reader) {
    handle(req, res, &reader);
  };
  server_->Post(any, with_body);
  server_->Put(any, with_body);
  server_->Patch(any, with_body);
  server_->Delete(any, with_body);
}

HttpServer::~HttpServer() = default;

bool HttpServer::valid() const { return server_->is_valid(); }

int HttpServer::bind(const std::string& host, int port) {
  if (port == 0) return server_->bind_to_any_port(host);
  return server_->bind_to_port(host, port) ? port : -1;
}

bool HttpServer::listen() { return server_->listen_after_bind(); }

void HttpServer::stop() { server_->stop(); }

bool HttpServer::is_running() const { return server_->is_running(); }

}  // namespace pedonav::server
