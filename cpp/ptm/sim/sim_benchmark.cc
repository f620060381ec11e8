// Rendering speed of the simulated studio against the frame period (1 / 262 Hz = 3.817 ms).
//
//   build/<dir>/bench/sim_benchmark            (tools/bench/sim_render.sh prints the table)
//
// BM_RenderFrame/<cameras>/<markers>: one genlocked frame (motors advanced, truth, occlusion,
// noise, disks) of a subject-sized cloud of markers (a 0.6 x 0.6 x 1.7 m box) seen by ceiling
// cameras aimed at it. The counter `x_frame_period` is the time per frame divided by the
// frame period: < 1 means faster than real time on one core.
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "ptm/sim/studio.h"

namespace ptm::sim {
namespace {

constexpr double kFrameRateHz = 262.0;

SimStudio MakeStudio(int num_cameras, int motion_blur_samples) {
  std::vector<Camera> cams;
  std::vector<MotorPair> motors;
  std::vector<Eigen::Vector2d> home;
  for (int i = 0; i < num_cameras; ++i) {
    const double phi = 2.0 * M_PI * i / std::max(num_cameras, 1);
    PanTiltHead head = PanTiltHead::CeilingMounted(
        Eigen::Vector3d(2500 * std::cos(phi), 2500 * std::sin(phi), 3000), phi + M_PI);
    Intrinsics in;
    in.alpha = 600;
    in.k1 = -0.12;
    in.k2 = 0.03;
    const AimResult aim = AimAt(head, Eigen::Vector3d(0, 0, 900), 0.0, 0.5);
    cams.emplace_back("cam" + std::to_string(i), in, head);
    motors.push_back({MotorAxisOptions{}, MotorAxisOptions{}});
    home.emplace_back(aim.pan, aim.tilt);
  }
  SimStudioOptions o;
  o.frame_rate_hz = kFrameRateHz;
  o.render.motion_blur_samples = motion_blur_samples;
  return SimStudio(cams, motors, home, o);
}

PointsX3 Subject(int num_markers, double dx) {
  Xorshift64Star rng(17);
  PointsX3 p(num_markers, 3);
  for (int i = 0; i < num_markers; ++i)
    p.row(i) << -300 + 600 * rng.Uniform() + dx, -300 + 600 * rng.Uniform(),
        50 + 1650 * rng.Uniform();
  return p;
}

void ReportPeriod(benchmark::State& state) {
  // (1/262 per iteration as a rate, inverted: seconds per iteration x 262 Hz, CPU time.)
  state.counters["x_frame_period"] =
      benchmark::Counter(1.0 / kFrameRateHz, benchmark::Counter::kIsIterationInvariantRate |
                                                 benchmark::Counter::kInvert);
}

void BM_RenderFrame(benchmark::State& state) {
  const int nc = static_cast<int>(state.range(0)), nm = static_cast<int>(state.range(1));
  SimStudio s = MakeStudio(nc, 1);
  std::vector<uint8_t> images;
  FrameTruth truth;
  std::vector<EncoderSample> log;
  int64_t k = 0;
  int64_t drawn = 0;
  for (auto _ : state) {
    const PointsX3 pts = Subject(nm, 2.0 * (k % 50));
    log.clear();
    s.RenderFrame(k++, pts, nullptr, nullptr, &images, &truth, &log);
    benchmark::DoNotOptimize(images.data());
    for (const CameraTruth& c : truth.cameras)
      for (uint8_t f : c.flags) drawn += (f & kDrawn) != 0;
  }
  ReportPeriod(state);
  state.counters["drawn_per_frame"] = static_cast<double>(drawn) / std::max<int64_t>(1, k);
}
BENCHMARK(BM_RenderFrame)
    ->ArgNames({"cameras", "markers"})
    ->Args({6, 48})
    ->Args({6, 0})
    ->Args({6, 12})
    ->Args({6, 24})
    ->Args({6, 96})
    ->Args({6, 192})
    ->Args({1, 48})
    ->Args({2, 48})
    ->Args({4, 48})
    ->Args({8, 48})
    ->Args({12, 48})
    ->Unit(benchmark::kMillisecond);

void BM_RenderFrameMotionBlur(benchmark::State& state) {
  const int samples = static_cast<int>(state.range(0));
  SimStudio s = MakeStudio(6, samples);
  std::vector<uint8_t> images;
  FrameTruth truth;
  int64_t k = 0;
  for (auto _ : state) {
    const PointsX3 pts = Subject(48, 2.0 * (k % 50));
    PointsX3 open = pts, close = pts;
    open.col(0).array() -= 3.0;  // ~3 m/s marker speed over a 1 ms exposure
    close.col(0).array() += 3.0;
    s.RenderFrame(k++, pts, &open, &close, &images, &truth, nullptr);
    benchmark::DoNotOptimize(images.data());
  }
  ReportPeriod(state);
}
BENCHMARK(BM_RenderFrameMotionBlur)
    ->ArgName("blur_samples")
    ->Arg(4)
    ->Arg(8)
    ->Unit(benchmark::kMillisecond);

void BM_NoiseFill(benchmark::State& state) {
  DarkNoiseTable t(6.0, 2.0);
  std::vector<uint8_t> img(512 * 512);
  uint64_t seed = 0;
  for (auto _ : state) {
    t.Fill(seed++, img.data(), static_cast<int64_t>(img.size()));
    benchmark::DoNotOptimize(img.data());
  }
  state.SetBytesProcessed(state.iterations() * static_cast<int64_t>(img.size()));
}
BENCHMARK(BM_NoiseFill)->Unit(benchmark::kMicrosecond);

void BM_MotorAxisSecond(benchmark::State& state) {
  MotorAxis axis(MotorAxisOptions{});
  double target = 0.5;
  for (auto _ : state) {
    axis.SetTarget(target = -target);
    axis.Step(1.0);
    benchmark::DoNotOptimize(axis.angle_rad());
  }
  state.SetLabel("one simulated second at 2 kHz");
}
BENCHMARK(BM_MotorAxisSecond)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace ptm::sim

BENCHMARK_MAIN();
