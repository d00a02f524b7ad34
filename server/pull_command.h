#pragma once

#include <atomic>
#include <iosfwd>
#include <string>

namespace pedonav::server {

// `pedonav pull phyphox URL`: polls a phone running phyphox with "Allow remote access" (one
// request per connection: keep-alive is reported to break it) and hands what it measured, as it
// arrives, to a pedonav session (--server) or to the two-file CSV (--out). It waits for the phone
// to start measuring, rides out the phone dropping off the network (resuming from the last time it
// had, for up to give_up_s), and stops cleanly when the phone stops measuring or on `interrupted`
// (SIGINT, SIGTERM), printing progress on err and the result on out. Exit 0 when stopped cleanly,
// 1 when the phone's experiment or the server cannot be used or the phone stayed away beyond
// give_up_s (what was pulled is handed on first), 2 for options it cannot use.
struct PullOptions {
  std::string app = "phyphox";
  std::string phone_url;   // http://PHONE:8080
  std::string server_url;  // post to a new session there ...
  std::string api_key;
  std::string name;       // of the session
  std::string device_id;  // of the session
  std::string out_dir;    // ... or write DIR/accelerometer.csv and DIR/gyroscope.csv
  double interval_s = 0.3;
  double give_up_s = 300.0;           // the phone unreachable for this long: stop
  std::string accelerometer_buffers;  // "accX,accY,accZ,acc_time": a custom experiment's buffers
  std::string gyroscope_buffers;
};

int run_pull(const PullOptions& options, const std::atomic<bool>& interrupted, std::ostream& out,
             std::ostream& err);

}  // namespace pedonav::server
