// Config: TOML file, flags over the file, validation errors that name the setting.
#include <gtest/gtest.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>

#include "model/data/error.h"
#include "server/config.h"

namespace motion::server {
namespace {

std::string write_temp(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / name;
  std::ofstream(path) << text;
  return path.string();
}

ServerConfig parse(std::vector<std::string> args) {
  CLI::App app;
  ConfigFlags flags(app);
  std::vector<const char*> argv{"motion-server"};
  for (auto& a : args) argv.push_back(a.c_str());
  app.parse(static_cast<int>(argv.size()), argv.data());
  return flags.resolve();
}

TEST(Config, FileThenFlags) {
  const std::string file = write_temp("motion-config-test.toml",
                                      "listen = \"0.0.0.0:6000\"\nmax_sessions = 7\n"
                                      "max_queue_delay_ms = 1.5\nlog_level = \"debug\"\n");
  const ServerConfig c = parse({"--config", file, "--max-sessions", "9"});
  EXPECT_EQ(c.listen, "0.0.0.0:6000");
  EXPECT_EQ(c.max_sessions, 9);  // the flag wins
  EXPECT_DOUBLE_EQ(c.max_queue_delay_ms, 1.5);
  EXPECT_EQ(c.log_level, "debug");
  EXPECT_EQ(c.metrics, "127.0.0.1:9464");  // default
}

TEST(Config, ShippedExampleParses) {
  ServerConfig c;
  load_config_file(std::string(MOTION_SOURCE_DIR) + "/deploy/motion-server.toml", c);
  EXPECT_NO_THROW(validate(c));
}

TEST(Config, ErrorsNameTheSetting) {
  auto fails_with = [](const std::string& text, const std::string& needle) {
    const std::string file = write_temp("motion-config-bad.toml", text);
    try {
      ServerConfig c;
      load_config_file(file, c);
      validate(c);
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      return;
    }
    ADD_FAILURE() << "no error for: " << text;
  };
  fails_with("max_sesions = 3\n", "max_sesions");
  fails_with("max_sessions = \"many\"\n", "max_sessions");
  fails_with("max_sessions = 0\n", "max_sessions");
  fails_with("max_fps = -3\n", "max_fps");
  fails_with("inference_threads = 1.5\n", "inference_threads");
  fails_with("tls_cert = \"a.pem\"\n", "tls_key");
  fails_with("log_level = \"loud\"\n", "log_level");
  fails_with("listen = \n", "motion-config-bad.toml:1");
  EXPECT_THROW(parse({"--max-batch", "0"}), InvalidArgument);
}

}  // namespace
}  // namespace motion::server
