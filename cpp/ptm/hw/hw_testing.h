// Test helpers of ptm/hw: a simulated driver on a free loopback port and a client for it.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <memory>
#include <thread>

#include "ptm/hw/driver_client.h"
#include "ptm/hw/sim_driver_server.h"

namespace ptm::hw::testing {

inline std::unique_ptr<SimDriverServer> StartServer(const RegisterMap& map = RegisterMap::Default(),
                                                    SimDriverServerOptions options = {}) {
  options.port = 0;  // a free port chosen by the kernel (>= 32768 on Linux)
  auto server = std::make_unique<SimDriverServer>(options, map);
  const Status s = server->Start();
  EXPECT_TRUE(s.ok()) << s.message;
  EXPECT_GE(server->port(), 15020);
  return server;
}

// The default response timeout is one no loaded test machine reaches; fault tests that need a
// timeout to expire pass a shorter one.
inline DriverOptions ClientOptions(const SimDriverServer& server, double timeout_ms = 5000.0) {
  DriverOptions o;
  o.protocol = Protocol::kTcp;
  o.host = "127.0.0.1";
  o.port = server.port();
  o.pan_unit = 1;
  o.tilt_unit = 2;
  o.response_timeout_ms = timeout_ms;
  o.retries = 0;
  o.name = "test-driver";
  return o;
}

// Calls `done` every millisecond until it returns true or `timeout_s` passes.
inline bool WaitFor(const std::function<bool()>& done, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return done();
}

}  // namespace ptm::hw::testing
