// Config: TOML file, flags over the file, validation errors that name the setting.
#include <gtest/gtest.h>

#include <CLI/CLI.hpp>
#include <fstream>

#include "model/data/error.h"
#include "server/operations/config.h"
#include "tests/temp_path.h"

namespace motion::server {
namespace {

// A file in this process's own temporary directory (tests/temp_path.h), so parallel test runs
// never share it and none is left behind.
std::string write_temp(const std::string& name, const std::string& text) {
  const auto path = test::temp_path("config_test_" + name);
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
  fails_with("max_running_jobs = 0\n", "max_running_jobs");
  fails_with("job_nice = 20\n", "job_nice");
  fails_with("job_threads = 0\n", "job_threads");
  fails_with("state_dir = 3\n", "state_dir");
  EXPECT_THROW(parse({"--max-batch", "0"}), InvalidArgument);
}

// motion-server's flag refuses it before anything starts; a config file read directly is named.
TEST(Config, MissingConfigFileIsNamed) {
  const std::string missing = write_temp("present.toml", "") + ".missing";
  try {
    parse({"--config", missing});
    ADD_FAILURE() << "no error for a missing --config file";
  } catch (const CLI::ValidationError& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
  }
  ServerConfig c;
  try {
    load_config_file(missing, c);
    ADD_FAILURE() << "no error for a missing config file";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
  }
}

// Each numeric setting at both ends of its range, and just outside them.
TEST(Config, EveryRangeIsChecked) {
  struct Range {
    const char* key;
    std::vector<const char*> good, bad;
  };
  const std::vector<Range> ranges = {
      {"max_sessions", {"1"}, {"0", "-1"}},
      {"max_frames_per_session", {"0", "1"}, {"-1"}},
      {"max_generate_frames", {"1"}, {"0"}},
      {"max_fps", {"0.001", "10000"}, {"0", "10000.5", "nan", "inf"}},
      {"max_batch", {"1", "65536"}, {"0", "65537"}},
      {"max_queue_delay_ms", {"0", "1000"}, {"-0.1", "1000.5", "nan"}},
      {"inference_threads", {"1", "256"}, {"0", "257"}},
      {"grpc_threads", {"0", "1024"}, {"-1", "1025"}},
      {"idle_timeout_seconds", {"0.001"}, {"0", "-1", "inf"}},
      {"shutdown_deadline_seconds", {"0", "30"}, {"-0.5", "nan"}},
  };
  for (const Range& r : ranges) {
    for (const char* v : r.good) {
      ServerConfig c;
      load_config_file(write_temp("range.toml", std::string(r.key) + " = " + v + "\n"), c);
      EXPECT_NO_THROW(validate(c)) << r.key << " = " << v;
    }
    for (const char* v : r.bad) {
      try {
        ServerConfig c;
        load_config_file(write_temp("range.toml", std::string(r.key) + " = " + v + "\n"), c);
        validate(c);
        ADD_FAILURE() << r.key << " = " << v << " accepted";
      } catch (const InvalidArgument& e) {
        EXPECT_NE(std::string(e.what()).find(r.key), std::string::npos) << e.what();
      }
    }
  }
  for (const char* empty : {"listen", "models_root", "default_model"}) {
    ServerConfig c;
    load_config_file(write_temp("range.toml", std::string(empty) + " = \"\"\n"), c);
    EXPECT_THROW(validate(c), InvalidArgument) << empty;
  }
}

}  // namespace
}  // namespace motion::server
