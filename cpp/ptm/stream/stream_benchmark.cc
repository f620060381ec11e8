// Cost to the publisher (the studio's realtime thread) of Publish(), by number of connected
// streaming clients, and publish -> client latency on loopback. Baseline: zero clients.
#include <arpa/inet.h>
#include <benchmark/benchmark.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <thread>
#include <vector>

#include "ptm/stream/server.h"

namespace {

using ptm::stream::Frame;
using ptm::stream::Parameters;
using ptm::stream::Server;
using ptm::stream::ServerOptions;

constexpr int kMarkers = 39;  // pyCGM Plug-in Gait marker set
constexpr int kBodies = 8;

Parameters Params() {
  Parameters p;
  p.frequency_hz = 262;
  for (int i = 0; i < kMarkers; ++i) p.labels.push_back("M" + std::to_string(i));
  for (int b = 0; b < kBodies; ++b) {
    ptm::stream::BodyDefinition d;
    d.name = "part" + std::to_string(b);
    d.points_mm = {{0, 0, 0}, {100, 0, 0}, {0, 100, 0}};
    p.bodies.push_back(d);
  }
  return p;
}

Frame MakeFrame(uint32_t n) {
  Frame f;
  f.frame_number = n;
  f.timestamp_us = static_cast<int64_t>(n) * 3817;
  f.points_mm.assign(kMarkers, {100.0 + n, 200, 300});
  f.bodies.resize(kBodies);
  for (auto& b : f.bodies) b.position_mm = {1, 2, 3};
  return f;
}

// A client thread that connects, asks for 3D+6D over TCP, and reads as fast as it can.
struct Reader {
  int fd = -1;
  std::thread thread;
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> frames{0};
  void Start(int port) {
    fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) return;
    const std::string cmd = "StreamFrames AllFrames 3D 6D";
    std::string p(8, '\0');
    const uint32_t size = static_cast<uint32_t>(8 + cmd.size() + 1), type = 1;
    std::memcpy(&p[0], &size, 4);
    std::memcpy(&p[4], &type, 4);
    p += cmd;
    p += '\0';
    (void)!send(fd, p.data(), p.size(), 0);
    thread = std::thread([this] {
      std::string buf;
      char tmp[65536];
      while (!stop) {
        pollfd pfd{fd, POLLIN, 0};
        if (poll(&pfd, 1, 50) <= 0) continue;
        const ssize_t n = recv(fd, tmp, sizeof tmp, 0);
        if (n <= 0) break;
        buf.append(tmp, static_cast<size_t>(n));
        size_t pos = 0;
        while (buf.size() - pos >= 8) {
          uint32_t sz, ty;
          std::memcpy(&sz, buf.data() + pos, 4);
          std::memcpy(&ty, buf.data() + pos + 4, 4);
          if (buf.size() - pos < sz) break;
          if (ty == 3) ++frames;
          pos += sz;
        }
        buf.erase(0, pos);
      }
    });
  }
  ~Reader() {
    stop = true;
    if (thread.joinable()) thread.join();
    if (fd >= 0) close(fd);
  }
};

// Time spent inside Publish() (the studio's realtime thread) with N streaming clients, paced at
// 2 kHz so the network thread keeps up (as it must at 262 fps). Manual time = the call only.
void BM_PublishCostPerClient(benchmark::State& state) {
  ServerOptions o;
  o.command_port = 0;
  o.discovery_port = -1;
  Server server(o);
  std::string err;
  if (!server.Start(&err)) {
    state.SkipWithError(err.c_str());
    return;
  }
  server.SetParameters(Params());
  std::vector<std::unique_ptr<Reader>> readers;
  for (int i = 0; i < state.range(0); ++i) {
    readers.push_back(std::make_unique<Reader>());
    readers.back()->Start(server.command_port());
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  Frame f = MakeFrame(1);
  uint32_t n = 0;
  std::vector<double> call_ns;
  call_ns.reserve(4096);
  for (auto _ : state) {
    f.frame_number = ++n;
    const auto t0 = std::chrono::steady_clock::now();
    server.Publish(f);
    const auto t1 = std::chrono::steady_clock::now();
    const double s = std::chrono::duration<double>(t1 - t0).count();
    state.SetIterationTime(s);
    call_ns.push_back(s * 1e9);
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  uint64_t received = 0;
  for (auto& r : readers) received += r->frames;
  std::sort(call_ns.begin(), call_ns.end());
  const auto stats = server.Stats();
  state.counters["clients"] = static_cast<double>(state.range(0));
  state.counters["p50_ns"] = call_ns[call_ns.size() / 2];
  state.counters["p99_ns"] = call_ns[std::min(call_ns.size() - 1, call_ns.size() * 99 / 100)];
  state.counters["received_per_client"] =
      state.range(0) ? static_cast<double>(received) / static_cast<double>(state.range(0)) : 0.0;
  state.counters["dropped"] = static_cast<double>(stats.frames_dropped + stats.ingress_dropped);
}
BENCHMARK(BM_PublishCostPerClient)->Arg(0)->Arg(1)->Arg(4)->Arg(16)->Iterations(2000)->UseManualTime();

// Frames per second one TCP client sustains: publish at a paced rate (sleep_until) for 0.5 s and
// count what the client received and what was dropped (oldest first) on the way. The sustained
// rate is the highest one with nothing dropped.
void BM_OneClientAtRate(benchmark::State& state) {
  ServerOptions o;
  o.command_port = 0;
  o.discovery_port = -1;
  Server server(o);
  std::string err;
  if (!server.Start(&err)) {
    state.SkipWithError(err.c_str());
    return;
  }
  server.SetParameters(Params());
  Reader reader;
  reader.Start(server.command_port());
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const double rate = static_cast<double>(state.range(0));
  const int n = static_cast<int>(rate * 0.5);
  uint64_t received = 0, lost = 0;
  double achieved = 0;
  for (auto _ : state) {
    const uint64_t before = reader.frames;
    const auto s0 = server.Stats();
    Frame f = MakeFrame(0);
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < n; ++i) {
      const auto due = t0 + std::chrono::nanoseconds(static_cast<int64_t>(1e9 * i / rate));
      std::this_thread::sleep_until(due);  // no spinning: the machine's cores are shared
      f.frame_number = static_cast<uint32_t>(i);
      f.timestamp_us = static_cast<int64_t>(1e6 * i / rate);
      server.Publish(f);
    }
    achieved = n / std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    const auto s1 = server.Stats();
    received = reader.frames - before;
    lost = (s1.frames_dropped - s0.frames_dropped) + (s1.ingress_dropped - s0.ingress_dropped);
  }
  state.counters["rate_fps"] = rate;
  state.counters["achieved_fps"] = achieved;
  state.counters["sent"] = n;
  state.counters["received"] = static_cast<double>(received);
  state.counters["dropped"] = static_cast<double>(lost);
}
BENCHMARK(BM_OneClientAtRate)
    ->Arg(262)->Arg(1000)->Arg(5000)->Arg(10000)->Arg(20000)->Arg(50000)->Arg(100000)
    ->Iterations(1)->UseRealTime()->Unit(benchmark::kMillisecond);

// Publish -> first byte of that frame's packet read by one client, at the studio's 262 fps.
void BM_LatencyLoopback(benchmark::State& state) {
  ServerOptions o;
  o.command_port = 0;
  o.discovery_port = -1;
  Server server(o);
  std::string err;
  if (!server.Start(&err)) {
    state.SkipWithError(err.c_str());
    return;
  }
  server.SetParameters(Params());
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(server.command_port()));
  inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  const std::string cmd = "StreamFrames AllFrames 3D 6D";
  std::string p(8, '\0');
  const uint32_t size = static_cast<uint32_t>(8 + cmd.size() + 1), type = 1;
  std::memcpy(&p[0], &size, 4);
  std::memcpy(&p[4], &type, 4);
  p += cmd;
  p += '\0';
  (void)!send(fd, p.data(), p.size(), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  char tmp[65536];
  while (recv(fd, tmp, sizeof tmp, MSG_DONTWAIT) > 0) {
  }
  std::vector<double> lat_us;
  uint32_t n = 0;
  std::string buf;
  for (auto _ : state) {
    const Frame f = MakeFrame(++n);
    const auto t0 = std::chrono::steady_clock::now();
    server.Publish(f);
    bool got = false;
    while (!got) {
      const ssize_t r = recv(fd, tmp, sizeof tmp, 0);
      if (r <= 0) {
        state.SkipWithError("connection lost");
        return;
      }
      buf.append(tmp, static_cast<size_t>(r));
      while (buf.size() >= 8) {
        uint32_t sz, ty;
        std::memcpy(&sz, buf.data(), 4);
        std::memcpy(&ty, buf.data() + 4, 4);
        if (buf.size() < sz) break;
        if (ty == 3) got = true;
        buf.erase(0, sz);
      }
    }
    lat_us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
    state.PauseTiming();
    std::this_thread::sleep_for(std::chrono::microseconds(3817));  // 262 fps
    state.ResumeTiming();
  }
  close(fd);
  std::sort(lat_us.begin(), lat_us.end());
  if (!lat_us.empty()) {
    state.counters["p50_us"] = lat_us[lat_us.size() / 2];
    state.counters["p99_us"] = lat_us[std::min(lat_us.size() - 1, lat_us.size() * 99 / 100)];
  }
}
BENCHMARK(BM_LatencyLoopback)->Iterations(2000)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
