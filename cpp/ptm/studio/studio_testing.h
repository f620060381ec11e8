// Test helpers shared by the studio's tests.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "ptm/geometry/camera.h"
#include "ptm/label/body_model.h"

namespace ptm::studio::testing {

// One rigid part "a" of four markers A0..A3 (tolerance 4 mm), the studio tests' subject.
inline label::BodyModel OnePartModel() {
  label::BodyModel m;
  m.marker_names = {"A0", "A1", "A2", "A3"};
  label::PartModel a;
  a.name = "a";
  a.markers = {0, 1, 2, 3};
  a.local_mm = {{0, 0, 0}, {130, 0, 0}, {20, 95, 0}, {40, 30, 70}};
  a.tolerance_mm = 4.0;
  m.parts = {a};
  return m;
}

// `n` ceiling-mounted pan-tilt cameras on a 3 m ring, 3 m up, `spacing_rad` apart from 45 deg
// (default: evenly round the ring), each aimed at (0, 0, 1000) mm.
inline std::vector<Camera> RingOfCameras(int n, double spacing_rad = 0) {
  if (spacing_rad <= 0) spacing_rad = 2 * M_PI / n;
  std::vector<Camera> cams;
  for (int i = 0; i < n; ++i) {
    const double ang = M_PI / 4 + i * spacing_rad;
    const Eigen::Vector3d pos(3000 * std::cos(ang), 3000 * std::sin(ang), 3000);
    PanTiltHead h = PanTiltHead::CeilingMounted(pos, std::atan2(-pos.y(), -pos.x()));
    Intrinsics in;
    in.alpha = 600;
    Camera c("cam" + std::to_string(i), in, h);
    const AimResult a = AimAt(h, {0, 0, 1000}, 0, 0.5);
    c.SetAngles(a.pan, a.tilt);
    cams.push_back(c);
  }
  return cams;
}

// Each camera's current angles (its home pose) and id, as ModbusHeads::Simulated takes them.
inline void HomesAndIds(const std::vector<Camera>& cams, std::vector<Eigen::Vector2d>* home,
                        std::vector<std::string>* ids) {
  for (const auto& c : cams) {
    home->emplace_back(c.pan(), c.tilt());
    ids->push_back(c.id());
  }
}

}  // namespace ptm::studio::testing
