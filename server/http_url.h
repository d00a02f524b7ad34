#pragma once

#include <optional>
#include <string>

namespace pedonav::server {

// An http(s) URL split for httplib::Client: "scheme://host[:port]" and the path ("/" when the URL
// has none, else as written, query included). nullopt for another scheme or no host.
struct SplitUrl {
  std::string origin;
  std::string path;
};

std::optional<SplitUrl> split_url(const std::string& url);

}  // namespace pedonav::server
