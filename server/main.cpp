// motion-server: the gRPC motion synthesis service. All logic lives in the `server` library.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <csignal>
#include <thread>

#include "server/operations/config.h"
#include "server/server.h"

int main(int argc, char** argv) {
  CLI::App app{"motion-server: streams synthesised human motion over gRPC"};
  motion::server::ConfigFlags flags(app);
  CLI11_PARSE(app, argc, argv);

  // SIGINT/SIGTERM are handled by one thread with sigwait; block them everywhere else first.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  try {
    const motion::server::ServerConfig config = flags.resolve();
    spdlog::set_level(spdlog::level::from_str(config.log_level));
    motion::server::MotionServer server(config);
    std::thread waiter([&] {
      int sig = 0;
      sigwait(&signals, &sig);
      spdlog::info("signal {}: graceful shutdown", sig == SIGINT ? "SIGINT" : "SIGTERM");
      server.shutdown(std::chrono::duration<double>(config.shutdown_deadline_seconds));
    });
    try {
      server.start();
    } catch (...) {
      pthread_kill(waiter.native_handle(), SIGTERM);
      waiter.join();
      throw;
    }
    server.wait();
    waiter.join();
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
