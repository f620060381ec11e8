// Encoder read round trip over loopback Modbus TCP (DriverClient -> SimDriverServer), and how
// many axes one thread can poll at the 262 Hz frame rate.
//
//   BM_EncoderReadRoundTrip   one ReadAxis (one Modbus request: status..clock block) per
//                             iteration; counters p50_us, p99_us, and axes_at_262Hz =
//                             floor(frame period / p99) (one axis read per frame each; the
//                             worst case), axes_at_262Hz_p50 the same from the median.
//   BM_PollSweep/N            one thread reads N axes (N / 2 simulated drivers, 2 axes each)
//                             per iteration; counters p50_us, p99_us of a sweep and
//                             fits_262Hz = 1 if the p99 sweep fits a frame period.
//   BM_PollerCpu/M            six heads polled at 500 Hz for 5 s (one iteration), M = 0: no
//                             polling (the simulated drivers alone), 1: one thread polling
//                             every link in turn (the previous HeadPoller), 2: HeadPoller (one
//                             thread per link); counters cpu_pct (whole process, % of one
//                             core), poll_cpu_pct (the polling threads only, from
//                             /proc/self/task), samples_per_head_s, poll_cpu_us_per_sample
//                             (the polling threads' CPU per encoder sample of one head; on a
//                             loaded machine the poll rates differ, this does not).
// The simulated drivers run in the same process (their threads share the cores).
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <memory>
#include <vector>

#include "ptm/hw/driver_client.h"
#include "ptm/hw/head_link.h"
#include "ptm/hw/head_poller.h"
#include "ptm/hw/sim_driver_server.h"

namespace ptm::hw {
namespace {

constexpr double kFramePeriodUs = 1e6 / 262.0;

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))];
}

struct Rig {
  std::vector<std::unique_ptr<SimDriverServer>> servers;
  std::vector<std::unique_ptr<DriverClient>> clients;
  explicit Rig(int num_drivers) {
    for (int i = 0; i < num_drivers; ++i) {
      SimDriverServerOptions so;
      so.port = 0;
      servers.push_back(std::make_unique<SimDriverServer>(so, RegisterMap::Default()));
      if (!servers.back()->Start().ok()) throw std::runtime_error("cannot start a simulated driver");
      DriverOptions o;
      o.port = servers.back()->port();
      o.response_timeout_ms = 100.0;
      clients.push_back(std::make_unique<DriverClient>(o, RegisterMap::Default()));
      if (!clients.back()->Connect().ok()) throw std::runtime_error("cannot connect");
    }
  }
};

void BM_EncoderReadRoundTrip(benchmark::State& state) {
  Rig rig(1);
  std::vector<double> us;
  us.reserve(1 << 16);
  AxisReading r;
  for (auto _ : state) {
    const int64_t t0 = SteadyNowNs();
    if (!rig.clients[0]->ReadAxis(Axis::kPan, &r).ok()) state.SkipWithError("read failed");
    us.push_back((SteadyNowNs() - t0) * 1e-3);
  }
  const double p99 = Percentile(us, 0.99);
  state.counters["p50_us"] = Percentile(us, 0.50);
  state.counters["p99_us"] = p99;
  state.counters["axes_at_262Hz"] = p99 > 0 ? std::floor(kFramePeriodUs / p99) : 0;
  const double p50 = Percentile(us, 0.50);
  state.counters["axes_at_262Hz_p50"] = p50 > 0 ? std::floor(kFramePeriodUs / p50) : 0;
}
BENCHMARK(BM_EncoderReadRoundTrip)->MinTime(2.0)->UseRealTime();

void BM_PollSweep(benchmark::State& state) {
  const int num_axes = static_cast<int>(state.range(0));
  Rig rig((num_axes + 1) / 2);
  std::vector<double> us;
  AxisReading r;
  for (auto _ : state) {
    const int64_t t0 = SteadyNowNs();
    for (int a = 0; a < num_axes; ++a) {
      if (!rig.clients[a / 2]->ReadAxis(a % 2 ? Axis::kTilt : Axis::kPan, &r).ok()) {
        state.SkipWithError("read failed");
      }
    }
    us.push_back((SteadyNowNs() - t0) * 1e-3);
  }
  const double p99 = Percentile(us, 0.99);
  state.counters["p50_us"] = Percentile(us, 0.50);
  state.counters["p99_us"] = p99;
  state.counters["fits_262Hz"] = p99 <= kFramePeriodUs ? 1 : 0;
}
BENCHMARK(BM_PollSweep)->Arg(2)->Arg(12)->Arg(24)->Arg(48)->MinTime(1.0)->UseRealTime();

double ProcessCpuS() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// CPU time of this process's threads whose name starts with "hw " (the polling threads), s.
double PollThreadsCpuS() {
  double ticks = 0;
  for (const auto& task : std::filesystem::directory_iterator("/proc/self/task")) {
    std::ifstream comm(task.path() / "comm");
    std::string name;
    std::getline(comm, name);
    if (name.rfind("hw ", 0) != 0) continue;
    std::ifstream stat(task.path() / "stat");
    std::string line;
    std::getline(stat, line);
    std::istringstream rest(line.substr(line.rfind(')') + 2));  // after "pid (comm) "
    std::string field;
    double utime = 0, stime = 0;
    for (int i = 3; i <= 15 && rest >> field; ++i) {  // fields 14, 15: utime, stime
      if (i == 14) utime = std::stod(field);
      if (i == 15) stime = std::stod(field);
    }
    ticks += utime + stime;
  }
  return ticks / static_cast<double>(sysconf(_SC_CLK_TCK));
}

void BM_PollerCpu(benchmark::State& state) {
  constexpr int kHeads = 6;
  constexpr double kRateHz = 500.0, kSeconds = 5.0;
  const int mode = static_cast<int>(state.range(0));
  std::vector<std::unique_ptr<SimDriverServer>> servers;
  std::vector<std::unique_ptr<HeadLink>> links;
  std::vector<HeadLink*> raw;
  for (int i = 0; i < kHeads; ++i) {
    SimDriverServerOptions so;
    so.port = 0;
    servers.push_back(std::make_unique<SimDriverServer>(so, RegisterMap::Default()));
    if (!servers.back()->Start().ok()) throw std::runtime_error("cannot start a simulated driver");
    DriverOptions o;
    o.port = servers.back()->port();
    o.response_timeout_ms = 100.0;
    links.push_back(std::make_unique<HeadLink>("cam" + std::to_string(i), o, RegisterMap::Default(),
                                               HeadLinkOptions{}, [](const std::string&) {}));
    raw.push_back(links.back().get());
  }
  for (auto _ : state) {
    const double cpu0 = ProcessCpuS(), poll0 = PollThreadsCpuS();
    const int64_t t0 = SteadyNowNs();
    const int64_t end = t0 + static_cast<int64_t>(kSeconds * 1e9);
    if (mode == 1) {  // the previous design: one thread, every link in turn
      double thread_cpu_s = 0;
      std::thread t([&] {
        const int64_t period = static_cast<int64_t>(1e9 / kRateHz);
        int64_t next = SteadyNowNs();
        while (SteadyNowNs() < end) {
          for (HeadLink* l : raw) l->Poll(SteadyNowNs());
          const int64_t now = SteadyNowNs();
          next += period;
          if (now > next) {
            next = now;
            continue;
          }
          std::this_thread::sleep_for(std::chrono::nanoseconds(next - now));
        }
        timespec ts{};
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
        thread_cpu_s = ts.tv_sec + 1e-9 * ts.tv_nsec;
      });
      t.join();
      state.counters["poll_cpu_pct"] = 100.0 * thread_cpu_s / kSeconds;
    } else if (mode == 2) {
      HeadPoller poller(raw, kRateHz);
      poller.Start();
      std::this_thread::sleep_for(std::chrono::nanoseconds(end - SteadyNowNs()));
      state.counters["poll_cpu_pct"] = 100.0 * (PollThreadsCpuS() - poll0) / kSeconds;
      poller.Stop();
    } else {
      std::this_thread::sleep_for(std::chrono::nanoseconds(end - SteadyNowNs()));
    }
    const double wall_s = (SteadyNowNs() - t0) * 1e-9;
    state.counters["cpu_pct"] = 100.0 * (ProcessCpuS() - cpu0) / wall_s;
    int64_t samples = 0;
    for (HeadLink* l : raw) samples += static_cast<int64_t>(l->History().size());
    state.counters["samples_per_head_s"] = samples / (kHeads * wall_s);
    if (samples > 0 && state.counters.count("poll_cpu_pct")) {
      const double poll_cpu_s = state.counters["poll_cpu_pct"] * 0.01 * kSeconds;
      state.counters["poll_cpu_us_per_sample"] = 1e6 * poll_cpu_s / static_cast<double>(samples);
    }
  }
}
BENCHMARK(BM_PollerCpu)->Arg(0)->Arg(1)->Arg(2)->Iterations(1)->UseRealTime()->Unit(benchmark::kSecond);

}  // namespace
}  // namespace ptm::hw

BENCHMARK_MAIN();
