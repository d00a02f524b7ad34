#include "server/serve_config.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <filesystem>

namespace pedonav::server {
namespace {

std::string env_name(const std::string& flag) {
  std::string name = "PEDONAV_";
  for (const char c : flag) {
    name += c == '-' ? '_' : static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  }
  return name;
}

}  // namespace

bool is_loopback_host(const std::string& host) {
  return host == "localhost" || host == "::1" || host.starts_with("127.");
}

std::string default_web_dir(const std::string& executable_path) {
  const std::filesystem::path exe_dir = std::filesystem::path(executable_path).parent_path();
  for (const std::filesystem::path& candidate :
       {exe_dir / ".." / "share" / "pedonav" / "web", exe_dir / ".." / ".." / "web",
        exe_dir / ".." / ".." / ".." / "web"}) {
    std::error_code error;
    if (std::filesystem::is_regular_file(candidate / "index.html", error)) {
      return std::filesystem::weakly_canonical(candidate, error).string();
    }
  }
  return "./web";
}

ConfigResult parse_serve_config(const std::vector<std::string>& args, const EnvLookup& env) {
  ServeConfig config;
  CLI::App app{"pedonav serve: the HTTP service", "pedonav serve"};
  const auto add = [&](const std::string& flag, auto& value, const std::string& help) {
    return app.add_option("--" + flag, value, help + " [" + env_name(flag) + "]");
  };
  std::vector<CLI::Option*> options = {
      add("host", config.host, "Address to listen on"),
      add("port", config.port, "Port (0: any free port)")->check(CLI::Range(0, 65535)),
      add("db", config.db, "SQLite database file, or a postgresql:// URI"),
      add("web", config.web, "Folder served at /"),
      add("api-keys-file", config.api_keys_file, "File of id:key lines"),
      add("api-keys", config.api_keys, "Comma-separated id:key entries"),
      add("threads", config.threads, "Requests served at once (SSE streams included)")
          ->check(CLI::Range(1, 20000)),
      add("max-connections", config.max_connections, "Open connections (beyond: 503)")
          ->check(CLI::Range(1, 1'000'000)),
      add("max-body-bytes", config.max_body_bytes, "Largest JSON body, after inflating"),
      add("max-upload-bytes", config.max_upload_bytes, "Largest recording upload"),
      add("max-samples-per-batch", config.max_samples_per_batch, "Samples in one batch"),
      add("max-sessions-per-key", config.max_sessions_per_key, "Sessions one API key may hold"),
      add("keep-alive-timeout", config.keep_alive_timeout_s, "Idle seconds before closing")
          ->check(CLI::Range(1, 3600)),
      add("header-timeout", config.header_timeout_s, "Seconds a request's headers may take")
          ->check(CLI::Range(1, 3600)),
      add("read-timeout", config.read_timeout_s, "Seconds each read of a body may wait")
          ->check(CLI::Range(1, 3600)),
      add("push-idle", config.push_idle_s, "Silent seconds that end a pushed recording")
          ->check(CLI::Range(1, 86400)),
      add("unload-idle", config.unload_idle_s, "Idle seconds before a session leaves memory")
          ->check(CLI::Range(60, 86400)),  // beyond an event stream's 15 s wait
      add("resident-steps", config.resident_steps, "Latest steps a session keeps in memory")
          ->check(CLI::Range(64, 100'000'000)),
      add("max-time-jump", config.max_time_jump_s, "Seconds a batch may jump ahead in time")
          ->check(CLI::Range(1, 86400 * 365)),
      add("max-event-streams", config.max_event_streams,
          "Event streams open at once (at most half of --threads)")
          ->check(CLI::Range(1, 1'000'000)),
      add("max-event-streams-per-key", config.max_event_streams_per_key,
          "Event streams one API key may hold open")
          ->check(CLI::Range(1, 1'000'000)),
      add("max-event-streams-per-ticket", config.max_event_streams_per_ticket,
          "Event streams one read ticket may hold open")
          ->check(CLI::Range(1, 1'000'000)),
      add("tls-cert", config.tls_cert, "PEM certificate: serve HTTPS"),
      add("tls-key", config.tls_key, "PEM private key for --tls-cert"),
  };
  CLI::Option* insecure = app.add_flag("--allow-insecure-remote", config.allow_insecure_remote,
                                       "Listen beyond loopback without API keys "
                                       "[PEDONAV_ALLOW_INSECURE_REMOTE]");
  bool no_access_log = false;
  CLI::Option* quiet = app.add_flag("--no-access-log", no_access_log,
                                    "No request log on stderr [PEDONAV_NO_ACCESS_LOG]");

  const std::vector<std::string> reversed(args.rbegin(), args.rend());
  try {
    std::vector<std::string> first_pass = reversed;  // CLI11 consumes what it parses
    app.parse(first_pass);
    // Environment for what the command line did not set, then validated the same way.
    std::vector<std::string> from_env;
    for (CLI::Option* option : options) {
      if (option->count() > 0) continue;
      const std::string flag = option->get_name().substr(2);
      if (const std::optional<std::string> value = env(env_name(flag))) {
        from_env.push_back("--" + flag);
        from_env.push_back(*value);
      }
    }
    for (const auto& [option, flag] :
         {std::pair{insecure, "allow-insecure-remote"}, std::pair{quiet, "no-access-log"}}) {
      const std::optional<std::string> value = env(env_name(flag));
      if (option->count() == 0 && value && *value != "0" && *value != "false" && !value->empty()) {
        from_env.push_back(std::string("--") + flag);
      }
    }
    if (!from_env.empty()) {
      std::vector<std::string> combined(from_env.rbegin(), from_env.rend());
      combined.insert(combined.begin(), reversed.begin(), reversed.end());
      app.clear();
      app.parse(combined);
    }
  } catch (const CLI::CallForHelp&) {
    return {std::nullopt, 0, app.help()};
  } catch (const CLI::ParseError& error) {
    return {std::nullopt, 2, std::string("pedonav serve: ") + error.what()};
  }
  config.access_log = !no_access_log;
  if (config.tls_cert.empty() != config.tls_key.empty()) {
    return {std::nullopt, 2, "pedonav serve: --tls-cert and --tls-key go together"};
  }
  return {config, 0, ""};
}

}  // namespace pedonav::server
