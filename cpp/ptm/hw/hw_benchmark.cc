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
// The simulated drivers run in the same process (their threads share the cores).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <memory>
#include <vector>

#include "ptm/hw/driver_client.h"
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

}  // namespace
}  // namespace ptm::hw

BENCHMARK_MAIN();
