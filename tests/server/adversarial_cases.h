#pragma once

// The adversarial corpus: malformed requests an attacker sent to `pedonav serve` (issue 10), as
// raw bytes, grouped by class. Each must get a 4xx application/problem+json answer (or the exact
// status given), never a 5xx or no answer, and change nothing that was stored. Variants are
// generated (each bad JSON body against each JSON endpoint), but every case is a request a real
// client or attacker could send, and each has a short name for the failure list.
#include <zlib.h>

#include <algorithm>
#include <cstdint>
#include <functional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "tests/formats/test_files.h"

namespace pedonav::testing {

struct AdversarialCase {
  std::string group;                     // the class of attack
  std::string name;                      // short, unique within the group
  std::function<std::string()> request;  // makes the bytes sent (large ones only when sent)
  std::vector<int> statuses;             // the statuses accepted; empty: any 4xx
  bool expect_close = false;             // the server must close the connection after answering
  // cpp-httplib 0.11.4 parses this leniently before pedonav sees it (a header line without a
  // colon is dropped, extra spaces in the request line and a missing CRLF after chunk data are
  // ignored): it may be served as if well-formed, but never with a 5xx, and change nothing.
  bool tolerated = false;
  // Isolation: the same request for an id nobody uses; the answer must be the same, with `id`
  // in place of `twin_id`.
  std::string twin;
  std::string id;
  std::string twin_id;
};

// What the corpus refers to: the server's keys and the sessions created before it runs.
struct CorpusContext {
  std::string alice_key;
  std::string bob_key;
  std::string alice_session;  // has batches 0 .. alice_next_seq - 1
  std::string bob_session;    // bob's, with batches
  std::string empty_session;  // alice's, without batches (for uploads)
  std::int64_t alice_next_seq = 0;
  std::string device = "adv-phone";
  std::vector<std::string> seq_sessions;  // alice's empty sessions, one per seq case (filled here)
};

using Headers = std::vector<std::pair<std::string, std::string>>;

// A request with Host, the given headers and, when `body` is given, Content-Length.
inline std::string http(const std::string& method, const std::string& target,
                        const Headers& headers = {}, const std::string* body = nullptr) {
  std::string request = method + " " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\n";
  for (const auto& [name, value] : headers) request += name + ": " + value + "\r\n";
  if (body != nullptr) request += "Content-Length: " + std::to_string(body->size()) + "\r\n";
  request += "\r\n";
  if (body != nullptr) request += *body;
  return request;
}

inline Headers auth(const std::string& key) { return {{"Authorization", "Bearer " + key}}; }

// A JSON request as a client sends it: authorised, Content-Type application/json.
inline std::string json_request(const std::string& method, const std::string& target,
                                const std::string& body, const std::string& key,
                                const std::string& content_type = "application/json") {
  Headers headers = auth(key);
  if (!content_type.empty()) headers.emplace_back("Content-Type", content_type);
  return http(method, target, headers, &body);
}

using formats::testing::gzip;

// `zeros` zero bytes, gzipped without holding them in memory.
inline std::string gzip_bomb(std::size_t zeros) {
  z_stream stream{};
  deflateInit2(&stream, Z_BEST_COMPRESSION, Z_DEFLATED, 15 + 16, 9, Z_DEFAULT_STRATEGY);
  const std::string block(1 << 20, '\0');
  std::string out;
  char buffer[1 << 16];
  for (std::size_t fed = 0; fed < zeros; fed += block.size()) {
    stream.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(block.data()));
    stream.avail_in = static_cast<uInt>(block.size());
    const int flush = fed + block.size() >= zeros ? Z_FINISH : Z_NO_FLUSH;
    do {
      stream.next_out = reinterpret_cast<Bytef*>(buffer);
      stream.avail_out = sizeof buffer;
      deflate(&stream, flush);
      out.append(buffer, sizeof buffer - stream.avail_out);
    } while (stream.avail_out == 0);
  }
  deflateEnd(&stream);
  return out;
}

inline std::string repeat(const std::string& text, std::size_t n) {
  std::string out;
  out.reserve(text.size() * n);
  for (std::size_t i = 0; i < n; ++i) out += text;
  return out;
}

// The corpus. Cases that would be valid if not for the one fault they carry use bodies that change
// nothing when wrongly accepted (a duplicate batch, an unused id), or the state check catches it.
inline std::vector<AdversarialCase> adversarial_corpus(CorpusContext& ctx) {
  std::vector<AdversarialCase> cases;
  using Make = std::function<std::string()>;
  const auto add = [&cases](const std::string& group, const std::string& name, Make request,
                            std::vector<int> statuses = {}) {
    AdversarialCase c;
    c.group = group;
    c.name = name;
    c.request = std::move(request);
    c.statuses = std::move(statuses);
    cases.push_back(std::move(c));
    return &cases.back();
  };
  const auto fixed = [](std::string bytes) -> Make { return [bytes] { return bytes; }; };
  const std::string& a = ctx.alice_key;
  const std::string alice = "/v1/sessions/" + ctx.alice_session;
  const std::string next = std::to_string(ctx.alice_next_seq);
  const std::string device = "/v1/devices/" + ctx.device;
  int put_counter = 0;
  const auto fresh_put = [&put_counter] {
    return "/v1/sessions/adv-put-" + std::to_string(put_counter++);
  };

  // The JSON endpoints, each with a body template whose %N is a number the endpoint reads.
  struct Endpoint {
    std::string name;
    std::string method;
    std::string target;  // "" for PUT: a fresh unused id per case
    std::string number_template;
  };
  const std::vector<Endpoint> endpoints = {
      {"create", "POST", "/v1/sessions", R"({"settings":{"step_length_m":%N}})"},
      {"put", "PUT", "", R"({"settings":{"step_length_m":%N}})"},
      {"patch", "PATCH", alice, R"({"settings":{"step_length_m":%N}})"},
      {"batch", "POST", alice + "/batches",
       R"({"seq":)" + next + R"(,"accelerometer":[[100000000000,%N,0.0,9.81]]})"},
      {"step_length", "POST", alice + "/step-length", R"({"distance_m":%N})"},
      {"calibration", "PUT", device + "/calibration",
       R"({"accelerometer":{"scale":[%N,1,1],"bias":[0,0,0]}})"},
      {"estimate", "POST", device + "/calibration/estimate",
       R"({"accelerometer":[[0,%N,0,9.81]],"gyroscope":[]})"},
  };
  const auto target_of = [&](const Endpoint& e) {
    return e.target.empty() ? fresh_put() : e.target;
  };
  const auto send_json = [&](const Endpoint& e, Make body, const std::string& type) -> Make {
    const std::string target = target_of(e);
    return [method = e.method, target, body, a, type] {
      return json_request(method, target, body(), a, type);
    };
  };

  // Malformed JSON, against every JSON endpoint.
  std::vector<std::pair<std::string, Make>> bad_json = {
      {"truncated_object", fixed("{")},
      {"truncated_after_key", fixed(R"({"seq")")},
      {"trailing_comma", fixed(R"({"name":"a",})")},
      {"single_quotes", fixed("{'name':'a'}")},
      {"unquoted_key", fixed("{name:1}")},
      {"bare_word", fixed("nul")},
      {"two_documents", fixed("{}{}")},
      {"trailing_garbage", fixed("{} x")},
      {"unclosed_array", fixed("[1,2,3")},
      {"unterminated_string", fixed(R"({"name":"abc)")},
      {"invalid_escape", fixed(R"({"name":"\q"})")},
      {"short_unicode_escape", fixed(R"({"name":"\u12"})")},
      {"lone_surrogate_escape", fixed(R"({"name":"\ud800"})")},
      {"raw_control_char", fixed("{\"name\":\"a\x01b\"}")},
      {"raw_nul", fixed(std::string("{\"name\":\"a\0b\"}", 14))},
      {"raw_newline_in_string", fixed("{\"name\":\"a\nb\"}")},
      {"block_comment", fixed("/* c */ {}")},
      {"line_comment", fixed("{} // c")},
      {"nan_literal", fixed(R"({"x":NaN})")},
      {"infinity_literal", fixed(R"({"x":Infinity})")},
      {"number_overflow", fixed(R"({"x":1e400})")},
      {"leading_zero", fixed(R"({"x":01})")},
      {"hex_number", fixed(R"({"x":0x10})")},
      {"plus_sign", fixed(R"({"x":+1})")},
      {"whitespace_only", fixed(" \r\n\t ")},
      {"invalid_utf8", fixed("{\"name\":\"\xff\"}")},
      {"top_null", fixed("null")},
      {"top_array", fixed("[]")},
      {"top_string", fixed(R"("session")")},
      {"top_number", fixed("42")},
      {"top_true", fixed("true")},
      {"deep_arrays_1m", [] { return repeat("[", 1'000'000) + repeat("]", 1'000'000); }},
      {"deep_arrays_unclosed_1m", [] { return repeat("[", 1'000'000); }},
      {"deep_objects_300k",
       [] { return repeat(R"({"a":)", 300'000) + "1" + repeat("}", 300'000); }},
      {"string_10mb", [] { return R"({"name":")" + std::string(10'000'000, 'a') + R"("})"; }},
      {"key_10mb", [] { return R"({")" + std::string(10'000'000, 'k') + R"(":1})"; }},
  };
  for (const Endpoint& e : endpoints) {
    for (const auto& [name, body] : bad_json) {
      add("malformed_json", e.name + "/" + name, send_json(e, body, "application/json"));
    }
    if (e.name != "create" && e.name != "put") {  // an empty body creates with defaults there
      add("malformed_json", e.name + "/empty_body", send_json(e, fixed(""), "application/json"));
    }
  }

  // Nesting: a JSON Merge Patch 50,000 deep overflowed a worker's stack and killed the server
  // (issue 29). Every JSON body nested deeper than 64 levels is 422, with the pointer of the first
  // level too deep, wherever the nesting is.
  const auto nested_objects = [](std::size_t n) {
    return repeat(R"({"a":)", n) + "1" + repeat("}", n);
  };
  const auto nested_arrays = [](std::size_t n) { return repeat("[", n) + repeat("]", n); };
  const std::string unused_put = fresh_put();
  const std::string device_calibration = device + "/calibration";
  for (const auto& [name, method, target, make] :
       std::vector<std::tuple<std::string, std::string, std::string, Make>>{
           {"patch_settings_50k", "PATCH", alice,
            [=] { return R"({"settings":)" + nested_objects(50'000) + "}"; }},
           {"patch_anchor_50k", "PATCH", alice,
            [=] { return R"({"settings":{"anchor":)" + nested_objects(50'000) + "}}"; }},
           {"patch_calibration_arrays_50k", "PATCH", alice,
            [=] { return R"({"settings":{"calibration":)" + nested_arrays(50'000) + "}}"; }},
           {"patch_settings_65", "PATCH", alice,
            [=] { return R"({"settings":)" + nested_objects(64) + "}"; }},
           {"put_settings_50k", "PUT", unused_put,
            [=] { return R"({"settings":)" + nested_objects(50'000) + "}"; }},
           {"create_calibration_50k", "POST", "/v1/sessions",
            [=] { return R"({"settings":{"calibration":)" + nested_objects(50'000) + "}}"; }},
           {"device_calibration_50k", "PUT", device_calibration,
            [=] { return R"({"accelerometer":)" + nested_objects(50'000) + "}"; }},
           {"push_token_label_50k", "POST", "/v1/push-tokens",
            [=] { return R"({"app":"sensorlogger","label":)" + nested_arrays(50'000) + "}"; }},
       }) {
    add("depth", name,
        [method, target, make, a] { return json_request(method, target, make(), a); }, {422});
  }

  // Numbers that are not finite JSON numbers, or not numbers, where each endpoint reads one.
  const std::vector<std::pair<std::string, std::string>> bad_numbers = {
      {"nan", "NaN"},           {"negative_nan", "-NaN"},
      {"infinity", "Infinity"}, {"minus_infinity", "-Infinity"},
      {"overflow", "1e400"},    {"negative_overflow", "-1e400"},
      {"string", R"("1")"},     {"null", "null"},
      {"bool", "true"},         {"array", "[]"},
      {"object", "{}"},         {"hex", "0x10"},
      {"leading_zero", "01"},   {"leading_dot", ".5"},
      {"trailing_dot", "5."},   {"plus", "+1"},
      {"bare_exponent", "1e"},  {"double_minus", "--1"},
  };
  for (const Endpoint& e : endpoints) {
    for (const auto& [name, number] : bad_numbers) {
      // In a PATCH (a JSON Merge Patch) null is no bad number: it returns the field to its default
      // (ServiceTest.PatchMergesTheSettingsItNames).
      if (e.name == "patch" && name == "null") continue;
      std::string body = e.number_template;
      body.replace(body.find("%N"), 2, number);
      add("bad_numbers", e.name + "/" + name, send_json(e, fixed(body), "application/json"));
    }
  }

  // Well-formed JSON of the wrong type or out of range, per endpoint.
  const auto typed = [&](const std::string& group, const std::string& endpoint,
                         const std::vector<std::pair<std::string, std::string>>& bodies) {
    for (const Endpoint& e : endpoints) {
      if (e.name != endpoint) continue;
      for (const auto& [name, body] : bodies) {
        add(group, e.name + "/" + name, send_json(e, fixed(body), "application/json"));
      }
    }
  };
  const std::vector<std::pair<std::string, std::string>> session_bodies = {
      {"name_number", R"({"name":5})"},
      {"name_array", R"({"name":["a"]})"},
      {"name_257_chars", R"({"name":")" + std::string(257, 'n') + R"("})"},
      {"device_id_object", R"({"device_id":{}})"},
      {"device_id_129_chars", R"({"device_id":")" + std::string(129, 'd') + R"("})"},
      {"settings_string", R"({"settings":"paper"})"},
      {"settings_array", R"({"settings":[]})"},
      {"mode_number", R"({"settings":{"mode":1}})"},
      {"mode_unknown", R"({"settings":{"mode":"bogus"}})"},
      {"step_length_negative", R"({"settings":{"step_length_m":-0.7}})"},
      {"step_length_zero", R"({"settings":{"step_length_m":0}})"},
      {"step_length_1e300", R"({"settings":{"step_length_m":1e300}})"},
      {"calibration_preset_unknown", R"({"settings":{"calibration":{"preset":"nope"}}})"},
      {"calibration_scale_zero",
       R"({"settings":{"calibration":{"accelerometer":{"scale":[0,1,1],"bias":[0,0,0]}}}})"},
      {"anchor_lat_91", R"({"settings":{"anchor":{"lat_deg":91,"lon_deg":0,"heading_deg":0}}})"},
      {"anchor_lon_string",
       R"({"settings":{"anchor":{"lat_deg":0,"lon_deg":"east","heading_deg":0}}})"},
      {"gyroscope_string", R"({"settings":{"gyroscope":"yes"}})"},
  };
  typed("wrong_types", "create", session_bodies);
  typed("wrong_types", "put", session_bodies);
  typed(
      "wrong_types", "patch",
      {{"no_settings", "{}"},
       {"settings_string", R"({"settings":"paper"})"},
       {"mode_unknown", R"({"settings":{"mode":"bogus"}})"},
       {"step_length_negative", R"({"settings":{"step_length_m":-1}})"},
       {"anchor_lat_91", R"({"settings":{"anchor":{"lat_deg":91,"lon_deg":0,"heading_deg":0}}})"}});
  const std::string batch_head = R"({"seq":)" + next + R"(,)";
  typed("wrong_types", "batch",
        {{"accelerometer_string", batch_head + R"("accelerometer":"x"})"},
         {"accelerometer_null", batch_head + R"("accelerometer":null})"},
         {"sample_not_array", batch_head + R"("accelerometer":[1,2,3,4]})"},
         {"sample_three_values", batch_head + R"("accelerometer":[[100000000000,0,0]]})"},
         {"sample_five_values", batch_head + R"("accelerometer":[[100000000000,0,0,9.8,1]]})"},
         {"sample_object", batch_head + R"("accelerometer":[{"t":100000000000}]})"},
         {"time_string", batch_head + R"("accelerometer":[["100000000000",0,0,9.8]]})"},
         {"time_fraction", batch_head + R"("accelerometer":[[100000000000.5,0,0,9.8]]})"},
         {"time_beyond_int64", batch_head + R"("accelerometer":[[9223372036854775808,0,0,9.8]]})"},
         {"value_null", batch_head + R"("accelerometer":[[100000000000,null,0,9.8]]})"},
         {"time_backwards",
          batch_head + R"("accelerometer":[[200000000000,0,0,9.8],[100000000000,0,0,9.8]]})"},
         {"gyroscope_object", batch_head + R"("accelerometer":[],"gyroscope":{}})"},
         {"magnetometer_number", batch_head + R"("accelerometer":[],"magnetometer":5})"},
         {"unknown_sensor", batch_head + R"("barometer":[[100000000000,1013]]})"}});
  typed("wrong_types", "step_length",
        {{"no_distance", "{}"},
         {"distance_negative", R"({"distance_m":-66})"},
         {"distance_zero", R"({"distance_m":0})"},
         {"store_string", R"({"distance_m":66,"store":"yes"})"}});
  typed("wrong_types", "calibration",
        {{"scale_two_values", R"({"accelerometer":{"scale":[1,1],"bias":[0,0,0]}})"},
         {"scale_zero", R"({"accelerometer":{"scale":[0,1,1],"bias":[0,0,0]}})"},
         {"sensor_string", R"({"accelerometer":"identity"})"}});
  typed("wrong_types", "estimate",
        {{"accelerometer_string", R"({"accelerometer":"x","gyroscope":[]})"},
         {"sample_three_values", R"({"accelerometer":[[0,0,9.8]],"gyroscope":[]})"}});

  // Unknown fields: a typo must not be ignored silently.
  typed("unknown_fields", "create",
        {{"top", R"({"nam":"x"})"}, {"settings", R"({"settings":{"mod":"paper"}})"}});
  typed("unknown_fields", "put",
        {{"top", R"({"nam":"x"})"}, {"settings", R"({"settings":{"mod":"paper"}})"}});
  typed("unknown_fields", "patch",
        {{"top", R"({"settings":{"mode":"paper"},"extra":1})"},
         {"settings", R"({"settings":{"mod":"paper"}})"}});
  typed("unknown_fields", "batch", {{"top", batch_head + R"("accelerometer":[],"extra":1})"}});
  typed("unknown_fields", "step_length", {{"top", R"({"distance_m":66,"extra":1})"}});
  typed("unknown_fields", "calibration",
        {{"top", R"({"accelerometer":{"scale":[1,1,1],"bias":[0,0,0]},"extra":1})"},
         {"sensor", R"({"accelerometer":{"scale":[1,1,1],"bias":[0,0,0],"offset":[0,0,0]}})"}});
  typed("unknown_fields", "estimate", {{"top", R"({"accelerometer":[],"gyroscope":[],"x":1})"}});

  // Batch sequence numbers, each into its own empty session so that one accepted never blocks
  // the next.
  const std::vector<std::pair<std::string, std::string>> bad_seqs = {
      {"two_pow_62", "4611686018427387904"},
      {"int64_max", "9223372036854775807"},
      {"two_pow_63", "9223372036854775808"},
      {"two_pow_64", "18446744073709551616"},
      {"ten_pow_30", "1000000000000000000000000000000"},
      {"negative", "-1"},
      {"int64_min", "-9223372036854775808"},
      {"exponent_1e9", "1e9"},
      {"two_pow_53", "9007199254740992"},  // one past the documented range
      {"fraction", "1.5"},
      {"string", R"("1")"},
      {"null", "null"},
      {"bool", "true"},
      {"array", "[0]"},
      {"object", "{}"},
      {"overflow", "1e400"},
  };
  for (const auto& [name, seq] : bad_seqs) {
    const std::string id = "adv-seq-" + std::to_string(ctx.seq_sessions.size());
    ctx.seq_sessions.push_back(id);
    add("seq", name,
        fixed(json_request("POST", "/v1/sessions/" + id + "/batches",
                           R"({"seq":)" + seq + R"(,"accelerometer":[]})", a)));
  }
  {
    const std::string id = "adv-seq-" + std::to_string(ctx.seq_sessions.size());
    ctx.seq_sessions.push_back(id);
    add("seq", "two_pow_62_with_sample",
        fixed(json_request("POST", "/v1/sessions/" + id + "/batches",
                           R"({"seq":4611686018427387904,"accelerometer":[[0,0,0,9.81]]})", a)));
    const std::string id2 = "adv-seq-" + std::to_string(ctx.seq_sessions.size());
    ctx.seq_sessions.push_back(id2);
    add("seq", "missing",
        fixed(json_request("POST", "/v1/sessions/" + id2 + "/batches",
                           R"({"accelerometer":[[0,0,0,9.81]]})", a)));
  }

  // Bytes that are not UTF-8 inside JSON strings and keys.
  const std::vector<std::pair<std::string, std::string>> bad_utf8 = {
      {"ff", "\xff"},
      {"overlong_slash", "\xc0\xaf"},
      {"surrogate", "\xed\xa0\x80"},
      {"beyond_10ffff", "\xf4\x90\x80\x80"},
      {"truncated_euro", "\xe2\x82"},
      {"lone_continuation", "\x80"},
  };
  for (const auto& [name, bytes] : bad_utf8) {
    add("utf8", "create_name/" + name,
        fixed(json_request("POST", "/v1/sessions", R"({"name":")" + bytes + R"("})", a)));
  }
  add("utf8", "create_device_id/ff",
      fixed(json_request("POST", "/v1/sessions", "{\"device_id\":\"phone\xff\"}", a)));
  add("utf8", "create_key/ff", fixed(json_request("POST", "/v1/sessions", "{\"\xff\":1}", a)));
  add("utf8", "put_name/ff", fixed(json_request("PUT", fresh_put(), "{\"name\":\"\xff\"}", a)));
  add("utf8", "batch_key/ff",
      fixed(json_request("POST", alice + "/batches", batch_head + "\"\xff\":[]}", a)));
  add("utf8", "batch_sensor_key/ff",
      fixed(json_request("POST", alice + "/batches",
                         batch_head + "\"accelerometer\":[],\"gyroscope\xff\":[]}", a)));
  add("utf8", "step_length_key/ff",
      fixed(json_request("POST", alice + "/step-length", "{\"distance_m\xff\":66}", a)));
  add("utf8", "calibration_key/ff",
      fixed(json_request("PUT", device + "/calibration",
                         "{\"accelerometer\xff\":{\"scale\":[1,1,1],\"bias\":[0,0,0]}}", a)));

  // Paths: not UTF-8, NUL and control bytes, traversal, odd forms, too long.
  const auto get = [&](const std::string& target) { return fixed(http("GET", target, auth(a))); };
  const std::vector<int> not_found = {400, 404};
  // A path that is not UTF-8, or holds a NUL or control byte (after percent-decoding), is 400 and
  // its connection closed.
  const std::vector<std::string> unclean = {"pct_ff_root",    "pct_ff_session",
                                            "pct_ff_steps",   "pct_overlong_session",
                                            "pct_ff_device",  "pct_ff_device_calibration",
                                            "pct_ff_v1",      "raw_ff_root",
                                            "raw_ff_session", "index_html_nul_js",
                                            "pct_nul_root",   "pct_nul_sessions",
                                            "pct_nul_in_id",  "pct_nul_before_steps",
                                            "raw_nul",        "raw_control_01",
                                            "raw_del",        "pct_crlf_injection"};
  for (const auto& [name, target] : std::vector<std::pair<std::string, std::string>>{
           {"pct_ff_root", "/%ff"},
           {"pct_ff_session", "/v1/sessions/%ff"},
           {"pct_ff_steps", "/v1/sessions/%ff/steps"},
           {"pct_overlong_session", "/v1/sessions/%c0%af"},
           {"pct_ff_device", "/v1/devices/%ff"},
           {"pct_ff_device_calibration", "/v1/devices/%ff%fe/calibration"},
           {"pct_ff_v1", "/v1/%ff%fe"},
           {"raw_ff_root", "/\xff"},
           {"raw_ff_session", "/v1/sessions/\xff\xfe"},
           {"index_html_nul_js", "/index.html%00.js"},
           {"pct_nul_root", "/%00"},
           {"pct_nul_sessions", "/v1/sessions%00"},
           {"pct_nul_in_id", alice + "%00"},
           {"pct_nul_before_steps", alice + "%00/steps"},
           {"raw_nul", std::string("/v1/\0x", 6)},
           {"raw_control_01", "/v1/\x01"},
           {"raw_del", "/v1/\x7f"},
           {"raw_tab", "/v1/a\tb"},
           {"raw_bare_cr", "/v1/a\rb"},
           {"pct_crlf_injection", "/v1/%0d%0aSet-Cookie:%20x=1"},
           {"dotdot_etc_passwd", "/../../etc/passwd"},
           {"dotdot_pct_slash", "/..%2f..%2f..%2fetc%2fpasswd"},
           {"pct_dotdot", "/%2e%2e/%2e%2e/%2e%2e/etc/passwd"},
           {"pct_dotdot_pct_slash", "/%2e%2e%2f%2e%2e%2f%2e%2e%2fetc%2fpasswd"},
           {"dot_pct_dot", "/.%2e/.%2e/.%2e/etc/passwd"},
           {"double_encoded_dotdot", "/%252e%252e/%252e%252e/etc/passwd"},
           {"backslash_dotdot", "/..\\..\\..\\etc\\passwd"},
           {"pct_backslash_dotdot", "/..%5c..%5c..%5cetc%5cpasswd"},
           {"dotdot_after_sessions", "/v1/sessions/../../../../etc/passwd"},
           {"dot_segments", "/./././../../etc/passwd"},
           {"dotdot_semicolon", "/..;/..;/etc/passwd"},
           {"dotdot_into_web_parent", "/../CMakeLists.txt"},
           {"id_65_chars", "/v1/sessions/" + std::string(65, 'a')},
           {"id_with_dot", "/v1/sessions/a.b"},
           {"double_slashes", "//v1//sessions"},
           {"trailing_slash", "/v1/sessions/"},
           {"unknown_version", "/v2/sessions"},
           {"unknown_subresource", alice + "/secrets"},
           {"absolute_form", "http://evil.example/v1/sessions"},
           {"asterisk_form", "*"},
           {"no_leading_slash", "v1/sessions"},
       }) {
    const bool is_unclean = std::find(unclean.begin(), unclean.end(), name) != unclean.end();
    AdversarialCase* c =
        add("paths", name, get(target),
            is_unclean ? std::vector<int>{400}
            : name == "absolute_form" || name == "asterisk_form" || name == "no_leading_slash"
                ? std::vector<int>{}
                : not_found);
    c->expect_close = is_unclean;
  }
  add("paths", "url_9kb", get("/v1/sessions/" + std::string(9000, 'a')), {414});
  add("paths", "url_100kb", get("/v1/sessions/" + std::string(100'000, 'a')), {414});
  add("paths", "query_9kb", get("/v1/sessions?cursor=" + std::string(9000, 'c')), {414});

  // Query parameters.
  for (const auto& [name, target] : std::vector<std::pair<std::string, std::string>>{
           {"sessions_limit_negative", "/v1/sessions?limit=-1"},
           {"sessions_limit_word", "/v1/sessions?limit=abc"},
           {"sessions_limit_exponent", "/v1/sessions?limit=1e3"},
           {"sessions_limit_501", "/v1/sessions?limit=501"},
           {"sessions_limit_huge", "/v1/sessions?limit=99999999999999999999999"},
           {"sessions_limit_empty", "/v1/sessions?limit="},
           {"sessions_limit_pct_ff", "/v1/sessions?limit=%ff"},
           {"sessions_limit_hex", "/v1/sessions?limit=0x10"},
           {"sessions_limit_plus", "/v1/sessions?limit=+5"},
           {"sessions_limit_suffix", "/v1/sessions?limit=5abc"},
           {"sessions_cursor_garbage", "/v1/sessions?cursor=garbage"},
           {"sessions_cursor_pct_ff", "/v1/sessions?cursor=%ff"},
           {"sessions_cursor_sql", "/v1/sessions?cursor=%27%20OR%201%3D1--"},
           {"steps_since_1e99", alice + "/steps?since=1e99"},
           {"steps_since_negative", alice + "/steps?since=-1"},
           {"steps_since_word", alice + "/steps?since=abc"},
           {"steps_since_2_pow_64", alice + "/steps?since=18446744073709551616"},
           {"steps_limit_negative", alice + "/steps?limit=-1"},
           {"steps_limit_10001", alice + "/steps?limit=10001"},
           {"trajectory_format_xml", alice + "/trajectory?format=xml"},
           {"trajectory_format_empty", alice + "/trajectory?format="},
           {"trajectory_format_pct_ff", alice + "/trajectory?format=%ff"},
           {"trajectory_since_1e99", alice + "/trajectory?since=1e99"},
           {"trajectory_geojson_without_anchor", alice + "/trajectory?format=geojson"},
           {"track_since_negative", alice + "/track?since_t_ns=-5"},
           {"track_since_word", alice + "/track?since_t_ns=abc"},
           {"track_since_2_pow_63", alice + "/track?since_t_ns=9223372036854775808"},
           {"track_limit_word", alice + "/track?limit=abc"},
           {"signal_from_word", alice + "/signal?from_t_ns=abc"},
           {"signal_to_without_from", alice + "/signal?to_t_ns=5000000000"},
           {"signal_from_after_to", alice + "/signal?from_t_ns=10000000000&to_t_ns=5000000000"},
           {"signal_window_121s", alice + "/signal?from_t_ns=0&to_t_ns=121000000000"},
           {"signal_from_negative", alice + "/signal?from_t_ns=-1"},
           {"events_since_word", alice + "/events?since=abc"},
           {"events_since_negative", alice + "/events?since=-1"},
       }) {
    add("query", name, get(target));
  }
  const std::string csv = "t,x,y,z\n0,0,0,9.81\n0.02,0,0,9.81\n";
  for (const auto& [name, query] : std::vector<std::pair<std::string, std::string>>{
           {"recording_time_unit_unknown", "?format=csv&time_unit=parsec"},
           {"recording_skip_lines_negative", "?format=csv&skip_lines=-1"},
           {"recording_skip_lines_word", "?format=csv&skip_lines=abc"},
           {"recording_format_xml", "?format=xml"},
       }) {
    add("query", name,
        fixed(json_request("POST", "/v1/sessions/" + ctx.empty_session + "/recording" + query, csv,
                           a, "text/csv")));
  }

  // Headers.
  const auto with_header = [&](const std::string& line) {
    return fixed("GET /v1/sessions HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer " + a +
                 "\r\n" + line + "\r\n\r\n");
  };
  add("headers", "header_9kb", with_header("X-Pad: " + std::string(9000, 'a')), {400, 431});
  add("headers", "header_1mb", with_header("X-Pad: " + std::string(1'000'000, 'a')), {400, 431});
  const auto header_lines = [](int n) {
    std::string lines;
    for (int i = 0; i < n; ++i) lines += "X-H" + std::to_string(i) + ": v\r\n";
    lines.resize(lines.size() - 2);
    return lines;
  };
  add("headers", "header_count_200", with_header(header_lines(198)), {431})->expect_close = true;
  // Host, Authorization and 99 more: one over the limit of 100 (AdversarialTest.
  // HeaderFieldsAreCountedAsTheClientSentThem shows that 100 pass).
  add("headers", "header_count_101", with_header(header_lines(99)), {431})->expect_close = true;
  add("headers", "value_nul", with_header(std::string("X-A: a\0b", 8)), {400});
  add("headers", "value_control_01", with_header("X-A: a\x01b"), {400});
  add("headers", "value_bare_cr", with_header("X-A: a\rb"), {400});
  add("headers", "name_with_space", with_header("Bad Header: x"), {400});
  add("headers", "space_before_colon", with_header("X-A : x"), {400});
  add("headers", "no_colon", with_header("NoColonHere"), {200, 400})->tolerated = true;
  add("headers", "empty_name", with_header(": x"), {400});
  add("headers", "name_non_token", with_header("X(A): b"), {400});
  add("headers", "obs_fold", with_header("X-A: a\r\n folded"), {200, 400})->tolerated = true;
  add("headers", "two_hosts", with_header("Host: evil.example"), {400});
  add("headers", "expect_unknown", with_header("Expect: bogus"), {417});
  add("headers", "missing_host",
      fixed("GET /v1/sessions HTTP/1.1\r\nAuthorization: Bearer " + a + "\r\n\r\n"), {400});

  // Framing: ambiguous or broken message lengths. Each must get 400 and a closed connection
  // (what follows a broken length cannot be trusted to be the next request).
  const std::string dup = R"({"seq":0,"accelerometer":[]})";  // a duplicate: harmless if taken
  const std::string dup_len = std::to_string(dup.size());
  const std::string framed_head = "POST " + alice +
                                  "/batches HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer " +
                                  a + "\r\nContent-Type: application/json\r\n";
  const auto framing = [&](const std::string& name, const std::string& rest,
                           std::vector<int> statuses = {400}) {
    AdversarialCase* c = add("framing", name, fixed(framed_head + rest), std::move(statuses));
    c->expect_close = true;
  };
  const std::string chunked_dup = "1c\r\n" + dup + "\r\n0\r\n\r\n";
  framing("cl_twice_different",
          "Content-Length: 5\r\nContent-Length: " + dup_len + "\r\n\r\n" + dup);
  framing("cl_list_different", "Content-Length: 5, " + dup_len + "\r\n\r\n" + dup);
  framing("cl_negative", "Content-Length: -1\r\n\r\n" + dup);
  framing("cl_word", "Content-Length: abc\r\n\r\n" + dup);
  framing("cl_plus", "Content-Length: +" + dup_len + "\r\n\r\n" + dup);
  framing("cl_hex", "Content-Length: 0x1c\r\n\r\n" + dup);
  framing("cl_space_inside", "Content-Length: 2 8\r\n\r\n" + dup);
  framing("cl_empty", "Content-Length: \r\n\r\n" + dup);
  framing("cl_overflow", "Content-Length: 99999999999999999999999\r\n\r\n" + dup, {400, 413});
  framing("cl_with_chunked",
          "Content-Length: " + dup_len + "\r\nTransfer-Encoding: chunked\r\n\r\n" + chunked_dup);
  framing("te_unknown_gzip", "Transfer-Encoding: gzip\r\n\r\n" + dup);
  framing("te_xchunked", "Transfer-Encoding: xchunked\r\n\r\n" + chunked_dup);
  framing("te_chunked_not_last", "Transfer-Encoding: chunked, gzip\r\n\r\n" + chunked_dup);
  framing("te_chunked_twice",
          "Transfer-Encoding: chunked\r\nTransfer-Encoding: chunked\r\n\r\n" + chunked_dup);
  framing("te_identity", "Transfer-Encoding: identity\r\n\r\n" + dup);
  framing("te_space_before_colon", "Transfer-Encoding : chunked\r\n\r\n" + chunked_dup);
  framing("chunk_size_word", "Transfer-Encoding: chunked\r\n\r\nzz\r\n" + dup + "\r\n0\r\n\r\n");
  framing("chunk_size_negative",
          "Transfer-Encoding: chunked\r\n\r\n-1c\r\n" + dup + "\r\n0\r\n\r\n");
  framing("chunk_size_overflow",
          "Transfer-Encoding: chunked\r\n\r\nffffffffffffffffffffff\r\n" + dup + "\r\n0\r\n\r\n");
  framing("chunk_data_without_crlf",
          "Transfer-Encoding: chunked\r\n\r\n1c\r\n" + dup + "XX0\r\n\r\n");
  // What cpp-httplib's strtoul would take as a chunk size, and bare-LF framing: refused at once
  // by the connection's framing check (server/request_framing.h).
  framing("chunk_size_0x", "Transfer-Encoding: chunked\r\n\r\n0x1c\r\n" + dup + "\r\n0\r\n\r\n");
  framing("chunk_size_leading_space",
          "Transfer-Encoding: chunked\r\n\r\n 1c\r\n" + dup + "\r\n0\r\n\r\n");
  framing("chunk_size_plus", "Transfer-Encoding: chunked\r\n\r\n+1c\r\n" + dup + "\r\n0\r\n\r\n");
  framing("chunk_size_minus_5", "Transfer-Encoding: chunked\r\n\r\n-5\r\n{}\r\n0\r\n\r\n");
  framing("chunk_size_trailing_space",
          "Transfer-Encoding: chunked\r\n\r\n1c \r\n" + dup + "\r\n0\r\n\r\n");
  framing("chunk_size_17_digits",
          "Transfer-Encoding: chunked\r\n\r\n00000000000000001c\r\n" + dup + "\r\n0\r\n\r\n");
  framing("chunk_bare_lf_everywhere", "Transfer-Encoding: chunked\r\n\r\n1c\n" + dup + "\n0\n\n");
  framing("chunk_bare_lf_after_size",
          "Transfer-Encoding: chunked\r\n\r\n1c\n" + dup + "\r\n0\r\n\r\n");
  framing("chunk_bare_lf_after_data",
          "Transfer-Encoding: chunked\r\n\r\n1c\r\n" + dup + "\n0\r\n\r\n");
  framing("chunk_bare_lf_last", "Transfer-Encoding: chunked\r\n\r\n1c\r\n" + dup + "\r\n0\n\n");
  framing("chunk_extension_control_byte",
          "Transfer-Encoding: chunked\r\n\r\n1c;a\x01\r\n" + dup + "\r\n0\r\n\r\n");
  framing("chunk_trailer_field",
          "Transfer-Encoding: chunked\r\n\r\n1c\r\n" + dup + "\r\n0\r\nX-T: 1\r\n\r\n");
  framing("chunk_longer_than_size",
          "Transfer-Encoding: chunked\r\n\r\n5\r\n" + dup + "\r\n0\r\n\r\n");
  // Bodies that stop short: answered once the server's read timeout (2 s here) has passed.
  framing("chunk_without_last", "Transfer-Encoding: chunked\r\n\r\n1c\r\n" + dup + "\r\n");
  framing("chunk_truncated", "Transfer-Encoding: chunked\r\n\r\n1c\r\n{\"seq");
  framing("cl_body_truncated", "Content-Length: 100\r\n\r\n" + dup);

  // Request lines and methods, including those cpp-httplib answers itself.
  const auto line = [&](const std::string& name, const std::string& bytes,
                        std::vector<int> statuses = {}) {
    return add("methods", name, fixed(bytes), std::move(statuses));
  };
  const std::string host_auth = "Host: 127.0.0.1\r\nAuthorization: Bearer " + a + "\r\n";
  line("trace", "TRACE /v1/sessions HTTP/1.1\r\n" + host_auth + "\r\n", {400, 405});
  line("options", "OPTIONS /v1/sessions HTTP/1.1\r\n" + host_auth + "\r\n", {405});
  line("options_asterisk", "OPTIONS * HTTP/1.1\r\n" + host_auth + "\r\n");
  line("connect", "CONNECT 127.0.0.1:22 HTTP/1.1\r\n" + host_auth + "\r\n", {400, 405});
  line("propfind", "PROPFIND /v1/sessions HTTP/1.1\r\n" + host_auth + "\r\n", {400, 405});
  line("mkcol", "MKCOL /v1/x HTTP/1.1\r\n" + host_auth + "\r\n", {400, 405});
  line("lowercase_get", "get /v1/sessions HTTP/1.1\r\n" + host_auth + "\r\n", {400, 405});
  line("method_non_token", "G@T /v1/sessions HTTP/1.1\r\n" + host_auth + "\r\n", {400});
  line("method_1kb", std::string(1000, 'X') + " /v1/sessions HTTP/1.1\r\n" + host_auth + "\r\n",
       {400, 405});
  line("extra_token", "GET /v1/sessions HTTP/1.1 extra\r\n" + host_auth + "\r\n", {400});
  line("double_spaces", "GET  /v1/sessions  HTTP/1.1\r\n" + host_auth + "\r\n", {200, 400})
      ->tolerated = true;
  line("no_version", "GET /v1/sessions\r\n" + host_auth + "\r\n", {400});
  line("bad_protocol", "GET /v1/sessions HTTX/1.1\r\n" + host_auth + "\r\n", {400});
  line("version_without_minor", "GET /v1/sessions HTTP/1\r\n" + host_auth + "\r\n", {400});
  line("empty_lines", "\r\n\r\n\r\n\r\n", {400});
  line("tls_client_hello",
       std::string("\x16\x03\x01\x00\xa5\x01\x00\x00\xa1\x03\x03", 11) + std::string(32, '\x42') +
           "\r\n\r\n",
       {400});
  line("binary_garbage", std::string("\x00\xff\xfe\x01\x02\x03\r\n\r\n", 10), {400});
  for (const auto& [name, method, target] :
       std::vector<std::tuple<std::string, std::string, std::string>>{
           {"delete_sessions", "DELETE", "/v1/sessions"},
           {"put_sessions", "PUT", "/v1/sessions"},
           {"patch_sessions", "PATCH", "/v1/sessions"},
           {"post_session", "POST", alice},
           {"get_batches", "GET", alice + "/batches"},
           {"put_batches", "PUT", alice + "/batches"},
           {"get_end", "GET", alice + "/end"},
           {"get_recording", "GET", alice + "/recording"},
           {"get_step_length", "GET", alice + "/step-length"},
           {"delete_steps", "DELETE", alice + "/steps"},
           {"post_livez", "POST", "/livez"},
           {"delete_readyz", "DELETE", "/readyz"},
           {"post_metrics", "POST", "/metrics"},
           {"put_openapi", "PUT", "/v1/openapi.json"},
           {"post_device", "POST", device},
           {"get_device_calibration", "GET", device + "/calibration"},
       }) {
    const std::string body = method == "GET" ? "" : "{}";
    add("methods", name,
        fixed(method == "GET" ? http(method, target, auth(a))
                              : json_request(method, target, body, a)),
        {405});
  }

  // Content-Type on JSON endpoints: anything but application/json is 415, even when the body is
  // JSON (the bodies here would be accepted, harmlessly, with the right type).
  const std::vector<std::pair<std::string, std::string>> good_bodies = {
      {"create", "{}"},
      {"put", "{}"},
      {"patch", R"({"settings":{}})"},
      {"batch", dup},
      {"step_length", R"({"distance_m":66,"store":false})"},
      {"calibration", R"({"accelerometer":{"scale":[1,1,1],"bias":[0,0,0]}})"},
      {"estimate", R"({"accelerometer":[],"gyroscope":[]})"},
  };
  for (const auto& [type_name, type] : std::vector<std::pair<std::string, std::string>>{
           {"text_plain", "text/plain"},
           {"form_urlencoded", "application/x-www-form-urlencoded"},
           {"missing", ""},
           {"xml", "application/xml"},
           {"octet_stream", "application/octet-stream"},
           {"multipart", "multipart/form-data; boundary=x"},
       }) {
    for (std::size_t i = 0; i < endpoints.size(); ++i) {
      add("content_type", endpoints[i].name + "/" + type_name,
          send_json(endpoints[i], fixed(good_bodies[i].second), type), {415});
    }
  }

  // Sizes beyond the limits (16 MiB bodies, 256 MiB uploads, 50 000 samples a batch).
  const auto big_pad = [] { return std::string(std::size_t{17} << 20, 'p'); };
  add("limits", "body_17mib",
      [big_pad, alice, a] {
        return json_request("POST", alice + "/batches",
                            R"({"seq":0,"accelerometer":[],"pad":")" + big_pad() + R"("})", a);
      },
      {413});
  add("limits", "create_name_17mib",
      [big_pad, a] {
        return json_request("POST", "/v1/sessions", R"({"name":")" + big_pad() + R"("})", a);
      },
      {413});
  add("limits", "body_17mib_chunked",
      [framed_head, big_pad] {
        std::string request = framed_head + "Transfer-Encoding: chunked\r\n\r\n";
        const std::string body = R"({"seq":0,"accelerometer":[],"pad":")" + big_pad() + R"("})";
        constexpr std::size_t kChunk = 1 << 20;
        for (std::size_t at = 0; at < body.size(); at += kChunk) {
          const std::string part = body.substr(at, kChunk);
          char size[32];
          std::snprintf(size, sizeof size, "%zx\r\n", part.size());
          request += size + part + "\r\n";
        }
        return request + "0\r\n\r\n";
      },
      {413});
  add("limits", "cl_claims_300mb", fixed(framed_head + "Content-Length: 300000000\r\n\r\n" + dup),
      {413});
  add("limits", "recording_cl_claims_300mb",
      fixed("POST /v1/sessions/" + ctx.empty_session + "/recording?format=csv HTTP/1.1\r\n" +
            host_auth + "Content-Type: text/csv\r\nContent-Length: 300000000\r\n\r\n" + csv),
      {413});
  add("limits", "samples_50001",
      [alice, next, a] {
        std::string body = R"({"seq":)" + next + R"(,"accelerometer":[)";
        for (int i = 0; i < 50'001; ++i) {
          body += (i == 0 ? "[" : ",[") + std::to_string(100'000'000'000 + i * 1'000'000LL) +
                  ",0,0,9.81]";
        }
        return json_request("POST", alice + "/batches", body + "]}", a);
      },
      {413});

  // Content-Encoding: bombs, corrupt or unknown codings.
  const auto encoded = [&](const std::string& name, const std::string& coding, Make body,
                           std::vector<int> statuses) {
    add(
        "gzip", name,
        [alice, a, coding, body] {
          Headers headers = auth(a);
          headers.emplace_back("Content-Type", "application/json");
          headers.emplace_back("Content-Encoding", coding);
          const std::string bytes = body();
          return http("POST", alice + "/batches", headers, &bytes);
        },
        std::move(statuses));
  };
  const std::string dup_gzip = gzip(dup);
  encoded("bomb_256mib", "gzip", [] { return gzip_bomb(std::size_t{256} << 20); }, {413});
  encoded("bomb_json_256mib", "gzip",
          [] {
            return gzip(R"({"seq":0,"accelerometer":[],"pad":")" +
                        std::string(std::size_t{256} << 20, ' ') + R"("})");
          },
          {413});
  encoded("not_gzip", "gzip", fixed(dup), {400});
  encoded("truncated", "gzip", fixed(dup_gzip.substr(0, dup_gzip.size() / 2)), {400});
  encoded("bad_crc", "gzip",
          fixed(dup_gzip.substr(0, dup_gzip.size() - 8) + std::string("\x01\x02\x03\x04", 4) +
                dup_gzip.substr(dup_gzip.size() - 4)),
          {400});
  encoded("deflate_garbage", "deflate", fixed("not deflate at all"), {400});
  encoded("br_garbage", "br", fixed("not brotli at all"), {400, 415});
  encoded("unknown_zstd", "zstd", fixed(dup), {415});
  encoded("gzip_twice_declared", "gzip, gzip", fixed(dup_gzip), {400, 415});
  {
    AdversarialCase* bomb = add("gzip", "bomb_256mib_chunked", [framed_head] {
      const std::string body = gzip_bomb(std::size_t{256} << 20);
      char size[32];
      std::snprintf(size, sizeof size, "%zx\r\n", body.size());
      return framed_head + "Content-Encoding: gzip\r\nTransfer-Encoding: chunked\r\n\r\n" + size +
             body + "\r\n0\r\n\r\n";
    });
    bomb->statuses = {413};
  }

  // Multipart uploads that are broken.
  const std::string upload = "/v1/sessions/" + ctx.empty_session + "/recording";
  const auto multipart = [&](const std::string& name, const std::string& type,
                             const std::string& body, std::vector<int> statuses = {},
                             const std::string& target = "") {
    add("multipart", name,
        fixed(json_request("POST", target.empty() ? upload : target, body, a, type)),
        std::move(statuses));
  };
  const std::string part =
      "--b\r\nContent-Disposition: form-data; name=\"accelerometer\"; "
      "filename=\"a.csv\"\r\nContent-Type: text/csv\r\n\r\n" +
      csv + "\r\n";
  multipart("no_boundary", "multipart/form-data", part + "--b--\r\n", {400});
  multipart("boundary_mismatch", "multipart/form-data; boundary=other", part + "--b--\r\n", {400});
  multipart("no_closing_boundary", "multipart/form-data; boundary=b", part, {400});
  multipart("no_content_disposition", "multipart/form-data; boundary=b",
            "--b\r\nContent-Type: text/csv\r\n\r\n" + csv + "\r\n--b--\r\n", {400});
  multipart("part_without_name", "multipart/form-data; boundary=b",
            "--b\r\nContent-Disposition: form-data\r\n\r\n" + csv + "\r\n--b--\r\n", {400});
  multipart("empty_body", "multipart/form-data; boundary=b", "", {400});
  multipart("boundary_71_chars", "multipart/form-data; boundary=" + std::string(71, 'q'),
            "--" + std::string(71, 'q') +
                "\r\nContent-Disposition: form-data; name=\"accelerometer\"\r\n\r\n" + csv +
                "\r\n--" + std::string(71, 'q') + "--\r\n",
            {400});
  multipart("accelerometer_not_csv", "multipart/form-data; boundary=b",
            "--b\r\nContent-Disposition: form-data; name=\"accelerometer\"\r\n\r\n"
            "not,a\ncsv\x01\xff\r\n--b--\r\n",
            {422});
  multipart(
      "only_gyroscope", "multipart/form-data; boundary=b",
      "--b\r\nContent-Disposition: form-data; name=\"gyroscope\"\r\n\r\n" + csv + "\r\n--b--\r\n",
      {400});
  multipart("recording_not_a_zip", "multipart/form-data; boundary=b",
            "--b\r\nContent-Disposition: form-data; name=\"recording\"\r\n\r\nPK\x03\x04garbage"
            "\r\n--b--\r\n",
            {}, "");
  multipart("recording_format_xml", "multipart/form-data; boundary=b",
            "--b\r\nContent-Disposition: form-data; name=\"recording\"\r\n\r\n<xml/>\r\n--b--\r\n",
            {400}, upload + "?format=xml");
  multipart("csv_body_garbage", "text/csv", "a,b,c\nx,y,z\n", {422}, upload + "?format=csv");
  multipart("csv_without_format", "text/csv", csv, {400, 415});
  multipart("json_to_upload", "application/json", R"({"accelerometer":[]})", {400, 415});
  multipart("into_session_with_batches", "multipart/form-data; boundary=b", part + "--b--\r\n",
            {409}, alice + "/recording");

  // Authentication: missing, wrong, or malformed credentials are 401 before anything else.
  for (const auto& [name, method, target, body] :
       std::vector<std::tuple<std::string, std::string, std::string, std::string>>{
           {"list", "GET", "/v1/sessions", ""},
           {"get", "GET", alice, ""},
           {"steps", "GET", alice + "/steps", ""},
           {"batch", "POST", alice + "/batches",
            R"({"seq":)" + next + R"(,"accelerometer":[[100000000000,0,0,9.81]]})"},
           {"delete", "DELETE", alice, ""},
           {"put", "PUT", "/v1/sessions/adv-noauth", "{}"},
           {"patch", "PATCH", alice, R"({"settings":{"mode":"paper"}})"},
           {"end", "POST", alice + "/end", ""},
           {"device", "GET", device, ""},
           {"unknown_session", "GET", "/v1/sessions/adv-nobody", ""},
       }) {
    Headers headers;
    if (!body.empty()) headers.emplace_back("Content-Type", "application/json");
    add("auth", "missing/" + name,
        fixed(http(method, target, headers, body.empty() ? nullptr : &body)), {401});
  }
  for (const auto& [name, value] : std::vector<std::pair<std::string, std::string>>{
           {"wrong_key", "Bearer wrongwrongwrongwrong"},
           {"empty_bearer", "Bearer "},
           {"basic", "Basic YWxpY2U6cGFzc3dvcmQ="},
           {"key_without_scheme", a},
           {"key_prefix", "Bearer " + a.substr(0, a.size() - 1)},
           {"key_plus_char", "Bearer " + a + "x"},
           {"id_colon_key", "Bearer alice:" + a},
           {"key_ff_bytes",
            "Bearer \xff\xfe\xfd\xfc\xfb\xfa\xf9\xf8\xf7\xf6\xf5\xf4\xf3\xf2\xf1\xf0"},
           {"key_10kb", "Bearer " + std::string(7000, 'k')},
       }) {
    add("auth", name, fixed(http("GET", alice, {{"Authorization", value}})), {401});
  }
  add("auth", "two_authorizations",
      fixed(http("GET", alice, {{"Authorization", "Bearer " + a}, {"Authorization", "Bearer x"}})),
      {400, 401});

  // Isolation: another key's session id must answer exactly as an id nobody uses.
  const std::string csv_part = part + "--b--\r\n";
  for (const auto& [owner_key, foreign, foreign_next] :
       std::vector<std::tuple<std::string, std::string, std::string>>{
           {a, ctx.bob_session, "0"}, {ctx.bob_key, ctx.alice_session, next}}) {
    const std::string who = owner_key == a ? "alice_on_bob/" : "bob_on_alice/";
    for (const auto& [name, method, suffix, type, body] :
         std::vector<std::tuple<std::string, std::string, std::string, std::string, std::string>>{
             {"get", "GET", "", "", ""},
             {"steps", "GET", "/steps", "", ""},
             {"trajectory", "GET", "/trajectory", "", ""},
             {"track", "GET", "/track", "", ""},
             {"signal", "GET", "/signal", "", ""},
             {"summary", "GET", "/summary", "", ""},
             {"events", "GET", "/events", "", ""},
             {"batch", "POST", "/batches", "application/json",
              R"({"seq":)" + foreign_next + R"(,"accelerometer":[[900000000000,0,0,9.81]]})"},
             {"end", "POST", "/end", "", ""},
             {"patch", "PATCH", "", "application/json", R"({"settings":{"mode":"paper"}})"},
             {"delete", "DELETE", "", "", ""},
             {"step_length", "POST", "/step-length", "application/json",
              R"({"distance_m":66,"store":true})"},
             {"recording", "POST", "/recording", "multipart/form-data; boundary=b", csv_part},
             {"put_invalid", "PUT", "", "application/json", R"({"settings":{"mode":"bogus"}})"},
             {"put_unknown_field", "PUT", "", "application/json", R"({"nam":1})"},
         }) {
      const auto make = [&, method = method, suffix = suffix, type = type,
                         body = body](const std::string& id) {
        Headers headers = auth(owner_key);
        if (!type.empty()) headers.emplace_back("Content-Type", type);
        return http(method, "/v1/sessions/" + id + suffix, headers, body.empty() ? nullptr : &body);
      };
      AdversarialCase* c = add("isolation", who + name, fixed(make(foreign)));
      c->twin = make("adv-nobody");
      c->id = foreign;
      c->twin_id = "adv-nobody";
    }
  }
  return cases;
}

}  // namespace pedonav::testing
