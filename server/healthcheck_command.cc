#include "server/healthcheck_command.h"

#include <httplib.h>

#include <optional>
#include <ostream>

#include "server/http_url.h"

namespace pedonav::server {

std::string default_health_url(const EnvLookup& env) {
  std::string host = env("PEDONAV_HOST").value_or("");
  if (host.empty() || host == "0.0.0.0" || host == "::" || host == "[::]") host = "127.0.0.1";
  if (host.find(':') != std::string::npos && !host.starts_with("[")) host = "[" + host + "]";
  const std::string port = env("PEDONAV_PORT").value_or("8080");
  const std::optional<std::string> cert = env("PEDONAV_TLS_CERT");
  const std::string scheme = cert && !cert->empty() ? "https" : "http";
  return scheme + "://" + host + ":" + port + "/readyz";
}

int run_healthcheck(const HealthcheckOptions& options, const EnvLookup& env, std::ostream& out,
                    std::ostream& err) {
  const bool derived = options.url.empty();
  const std::string url = derived ? default_health_url(env) : options.url;
  const std::optional<SplitUrl> split = split_url(url);
  if (!split) {
    err << "pedonav healthcheck: cannot use URL '" << url
        << "'; expected http://host[:port]/path or https://...\n";
    return 2;
  }
  httplib::Client client(split->origin);
  if (!client.is_valid()) {
    err << "pedonav healthcheck: cannot use URL '" << url << "'\n";
    return 2;
  }
  client.set_connection_timeout(options.timeout_s, 0);
  client.set_read_timeout(options.timeout_s, 0);
  client.set_write_timeout(options.timeout_s, 0);
#ifdef CPPHTTPLIB_OPENSSL_SUPPORT
  client.enable_server_certificate_verification(!(options.insecure || derived));
#endif
  const httplib::Result result = client.Get(split->path);
  if (!result) {
    err << "pedonav healthcheck: " << url << ": no answer (" << httplib::to_string(result.error())
        << ")\n";
    return 1;
  }
  const bool healthy = result->status >= 200 && result->status < 300;
  (healthy ? out : err) << (healthy ? "" : "pedonav healthcheck: ") << url << ": " << result->status
                        << " " << result->body << (result->body.ends_with('\n') ? "" : "\n");
  return healthy ? 0 : 1;
}

}  // namespace pedonav::server
