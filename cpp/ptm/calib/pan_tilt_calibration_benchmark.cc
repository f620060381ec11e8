// Time and iterations of the all-at-once calibration of one camera, 50 orientations x 20
// markers, from the nominal configuration (goal <= 0.5 s; the paper: 955 s for 120,000 gradient
// iterations on a Pentium III 800 MHz), and the all-at-once vs sequential comparison.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <ctime>

#include "ptm/calib/pan_tilt_calibration.h"
#include "ptm/calib/sweep_simulator.h"

namespace ptm {
namespace {

struct Setup {
  Camera nominal{"cam0", Intrinsics(),
                 PanTiltHead::CeilingMounted(Eigen::Vector3d(0, 0, 2800), 0.0)};
  Camera truth;
  CalibrationFrame frame;
  std::vector<PanTiltObservation> obs;
  explicit Setup(uint64_t seed) {
    truth = PerturbCamera(nominal, CameraPerturbation(), seed);
    // A compact frame (1 m x 1 m x 1 m at ~3.7 m) so that all 20 markers stay in view.
    frame = MakeBoxFrame(20, Eigen::Vector3d(2600, -500, 200), Eigen::Vector3d(3600, 500, 1200), seed);
    SweepOptions so;
    so.offset_fraction_of_fov = 0.15;
    obs = SimulateSweep(nominal, truth, frame, so, seed + 1);
  }
};

// Worst pointing error at 4 m over the sweep's own orientations.
double MaxPointingErrorMm(const Camera& est, const Camera& truth,
                          const std::vector<PanTiltObservation>& obs) {
  double worst = 0;
  for (const auto& o : obs)
    worst = std::max(worst, PointingErrorMm(est, truth, o.pan_rad, o.tilt_rad));
  return worst;
}

void BM_AllAtOnce50x20(benchmark::State& state) {
  const Setup s(1);
  PanTiltCalibrationOptions o;
  o.compute_covariance = state.range(0) != 0;
  int iterations = 0;
  double cpu_s = 0;
  for (auto _ : state) {
    const std::clock_t c0 = std::clock();
    const auto r = CalibratePanTilt(s.nominal, s.frame, s.obs, o);
    cpu_s += static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    if (!r.IsValid()) state.SkipWithError(r.message.c_str());
    iterations = r.iterations;
    benchmark::DoNotOptimize(r.rms_px);
  }
  state.counters["observations"] = static_cast<double>(s.obs.size());
  state.counters["lm_iterations"] = iterations;
  // The paper: 955 s for 120,000 gradient iterations (Pentium III 800 MHz); ratio on CPU time.
  state.counters["paper_955s_over_cpu"] = 955.0 / (cpu_s / state.iterations());
}
BENCHMARK(BM_AllAtOnce50x20)->Arg(0)->Arg(1)->ArgName("covariance")->Unit(benchmark::kMillisecond);

void BM_Sequential50x20(benchmark::State& state) {
  const Setup s(1);
  PanTiltCalibrationOptions o;
  o.compute_covariance = false;
  for (auto _ : state) {
    const auto r = CalibratePanTiltSequential(s.nominal, s.frame, s.obs, o);
    benchmark::DoNotOptimize(r.rms_px);
  }
}
BENCHMARK(BM_Sequential50x20)->Unit(benchmark::kMillisecond);

void PrintComparison() {
  std::printf("\nAll-at-once vs sequential, one camera, 50 orientations x 20 markers, 0.1 px noise\n");
  std::printf("%-5s %-12s %8s %8s %8s %10s %10s\n", "seed", "method", "obs", "iters", "time_s",
              "rms_px", "point4m_mm");
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    const Setup s(seed);
    PanTiltCalibrationOptions o;
    const auto a = CalibratePanTilt(s.nominal, s.frame, s.obs, o);
    const auto q = CalibratePanTiltSequential(s.nominal, s.frame, s.obs, o);
    std::printf("%-5d %-12s %8zu %8d %8.3f %10.4f %10.4f\n", static_cast<int>(seed), "all-at-once",
                s.obs.size(), a.iterations, a.solve_time_s, a.rms_px,
                MaxPointingErrorMm(a.ToCamera(), s.truth, s.obs));
    std::printf("%-5d %-12s %8zu %8d %8.3f %10.4f %10.4f\n", static_cast<int>(seed), "sequential",
                s.obs.size(), q.iterations, q.solve_time_s, q.rms_px,
                MaxPointingErrorMm(q.ToCamera(), s.truth, s.obs));
    std::printf("%-5d %-12s %8s %8s %8s %10.4f %10.4f\n", static_cast<int>(seed), "nominal", "",
                "", "", a.initial_rms_px, MaxPointingErrorMm(s.nominal, s.truth, s.obs));
    if (seed == 1)
      std::printf("      paper: 955 s / %.3f s = %.0fx faster, %d LM iterations vs 120000\n",
                  a.solve_time_s, 955.0 / a.solve_time_s, a.iterations);
  }
  std::printf("\n");
}

}  // namespace
}  // namespace ptm

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  ptm::PrintComparison();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
