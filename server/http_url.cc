#include "server/http_url.h"

namespace pedonav::server {

std::optional<SplitUrl> split_url(const std::string& url) {
  const std::size_t scheme_end = url.find("://");
  if (scheme_end == std::string::npos) return std::nullopt;
  const std::string scheme = url.substr(0, scheme_end);
  if (scheme != "http" && scheme != "https") return std::nullopt;
  const std::size_t path_start = url.find('/', scheme_end + 3);
  SplitUrl split;
  split.origin = url.substr(0, path_start);
  split.path = path_start == std::string::npos ? "/" : url.substr(path_start);
  if (split.origin.size() == scheme_end + 3) return std::nullopt;  // no host
  return split;
}

}  // namespace pedonav::server
