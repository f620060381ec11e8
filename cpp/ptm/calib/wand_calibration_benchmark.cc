// Wand calibration of six fixed cameras (issue 27: <= 10 s on this machine). Prints the solve time
// and the accuracy; exits non-zero when the time budget or the accuracy is missed.
//   build/release/bench/wand_calibration_benchmark [frames=3000] [budget_s=10]
#include <chrono>
#include <cstdio>
#include <cstdlib>

#include "ptm/calib/wand_calibration.h"
#include "ptm/calib/wand_simulator.h"

int main(int argc, char** argv) {
  const int frames = argc > 1 ? std::atoi(argv[1]) : 3000;
  const double budget_s = argc > 2 ? std::atof(argv[2]) : 10.0;
  const ptm::WandScene s = ptm::MakeWandScene(6, frames, 0.1, 42);
  const auto t0 = std::chrono::steady_clock::now();
  ptm::WandCalibrationSummary r =
      ptm::CalibrateWand(s.initial, s.wand, s.sightings, ptm::WandCalibrationOptions());
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (r.status != ptm::CalibStatus::kSuccess) {
    std::printf("wand calibration failed: %s\n", r.message.c_str());
    return 1;
  }
  const ptm::FloorAlignment a =
      ptm::AlignFloorFrame(s.floor_model, ptm::TriangulateStaticMarkers(r.cameras, s.floor_centroids));
  if (!a.ok) {
    std::printf("floor frame: %s\n", a.message.c_str());
    return 1;
  }
  ptm::ApplyWorldFrame(a.world_from_calib, &r.cameras);
  double worst_mm = 0;
  for (size_t c = 0; c < s.truth.size(); ++c) {
    worst_mm = std::max(worst_mm, (r.cameras[c].Center() - s.truth[c].Center()).norm());
  }
  std::printf("cameras %zu  sightings %zu  frames %d  iterations %d\n", s.truth.size(),
              s.sightings.size(), r.num_frames, r.iterations);
  std::printf("init %.2f s  solve %.2f s  total %.2f s (budget %.1f s)\n", r.init_time_s,
              r.solve_time_s, wall, budget_s);
  std::printf("rms %.4f px (noise 0.1)  wand length |err| mean %.3f mm p95 %.3f mm  "
              "worst centre error %.2f mm\n",
              r.rms_px, r.length_error_mean_mm, r.length_error_p95_mm, worst_mm);
  // Accuracy guards: the fit reaches the noise floor, the centres are within a few mm.
  const bool ok = wall <= budget_s && r.rms_px <= 0.11 && r.length_error_mean_mm < 1.0 && worst_mm < 10.0;
  std::printf("%s\n", ok ? "PASS" : "FAIL");
  return ok ? 0 : 1;
}
