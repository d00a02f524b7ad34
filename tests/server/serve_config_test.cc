#include "server/serve_config.h"

#include <gtest/gtest.h>

#include <map>

namespace pedonav::server {
namespace {

EnvLookup env_of(std::map<std::string, std::string> values) {
  return [values = std::move(values)](const std::string& name) -> std::optional<std::string> {
    const auto it = values.find(name);
    return it == values.end() ? std::nullopt : std::optional<std::string>(it->second);
  };
}

TEST(ServeConfigTest, DefaultsMatchTheContract) {
  const ConfigResult result = parse_serve_config({}, env_of({}));
  ASSERT_TRUE(result.config) << result.message;
  EXPECT_EQ(result.config->host, "127.0.0.1");
  EXPECT_EQ(result.config->port, 8080);
  EXPECT_EQ(result.config->db, "./pedonav.db");
  EXPECT_FALSE(result.config->allow_insecure_remote);
  EXPECT_EQ(result.config->unload_idle_s, 300);
  EXPECT_EQ(result.config->resident_steps, 8192u);
}

TEST(ServeConfigTest, FlagsWinOverEnvironmentWhichWinsOverDefaults) {
  const ConfigResult result = parse_serve_config({"--port", "9001", "--db", "/tmp/flag.db"},
                                                 env_of({{"PEDONAV_PORT", "7000"},
                                                         {"PEDONAV_DB", "/tmp/env.db"},
                                                         {"PEDONAV_HOST", "0.0.0.0"},
                                                         {"PEDONAV_MAX_BODY_BYTES", "1234"},
                                                         {"PEDONAV_UNLOAD_IDLE", "600"},
                                                         {"PEDONAV_ALLOW_INSECURE_REMOTE", "1"}}));
  ASSERT_TRUE(result.config) << result.message;
  EXPECT_EQ(result.config->port, 9001);
  EXPECT_EQ(result.config->db, "/tmp/flag.db");
  EXPECT_EQ(result.config->host, "0.0.0.0");
  EXPECT_EQ(result.config->max_body_bytes, 1234u);
  EXPECT_EQ(result.config->unload_idle_s, 600);
  EXPECT_TRUE(result.config->allow_insecure_remote);
}

TEST(ServeConfigTest, BadValuesAreErrorsNamingTheFlag) {
  const ConfigResult port = parse_serve_config({"--port", "70000"}, env_of({}));
  EXPECT_FALSE(port.config);
  EXPECT_EQ(port.exit_code, 2);
  EXPECT_NE(port.message.find("port"), std::string::npos) << port.message;
  const ConfigResult env_port = parse_serve_config({}, env_of({{"PEDONAV_PORT", "http"}}));
  EXPECT_FALSE(env_port.config);
  const ConfigResult tls = parse_serve_config({"--tls-cert", "a.pem"}, env_of({}));
  EXPECT_FALSE(tls.config);
  EXPECT_NE(tls.message.find("--tls-key"), std::string::npos);
  EXPECT_FALSE(parse_serve_config({"--bogus"}, env_of({})).config);
  EXPECT_FALSE(parse_serve_config({"--unload-idle", "10"}, env_of({})).config);
  EXPECT_FALSE(parse_serve_config({"--resident-steps", "10"}, env_of({})).config);
}

TEST(ServeConfigTest, TlsFilesComeFromTheEnvironmentToo) {
  const ConfigResult result = parse_serve_config(
      {"--tls-key", "flag.key"},
      env_of({{"PEDONAV_TLS_CERT", "/etc/pedonav/cert.pem"}, {"PEDONAV_TLS_KEY", "env.key"}}));
  ASSERT_TRUE(result.config) << result.message;
  EXPECT_EQ(result.config->tls_cert, "/etc/pedonav/cert.pem");
  EXPECT_EQ(result.config->tls_key, "flag.key");
}

TEST(ServeConfigTest, HelpIsNotAnError) {
  const ConfigResult result = parse_serve_config({"--help"}, env_of({}));
  EXPECT_FALSE(result.config);
  EXPECT_EQ(result.exit_code, 0);
  EXPECT_NE(result.message.find("PEDONAV_DB"), std::string::npos);
}

TEST(ServeConfigTest, RecognisesLoopbackHosts) {
  EXPECT_TRUE(is_loopback_host("127.0.0.1"));
  EXPECT_TRUE(is_loopback_host("localhost"));
  EXPECT_TRUE(is_loopback_host("::1"));
  EXPECT_FALSE(is_loopback_host("0.0.0.0"));
  EXPECT_FALSE(is_loopback_host("192.168.1.5"));
}

}  // namespace
}  // namespace pedonav::server
