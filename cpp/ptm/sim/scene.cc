#include "ptm/sim/scene.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace ptm::sim {

bool PolyhedraSceneOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = "PolyhedraSceneOptions." + m;
    return false;
  };
  if (num_bodies < 0) return fail("num_bodies must be >= 0, got " + std::to_string(num_bodies));
  if (min_markers_per_body < 3 || max_markers_per_body < min_markers_per_body)
    return fail("markers per body must satisfy 3 <= min <= max, got [" +
                std::to_string(min_markers_per_body) + ", " + std::to_string(max_markers_per_body) +
                "]");
  if (num_distractors < 0)
    return fail("num_distractors must be >= 0, got " + std::to_string(num_distractors));
  if (!((volume_max_mm - volume_min_mm).array() > 0.0).all())
    return fail("volume_max_mm must exceed volume_min_mm on every axis");
  if (!(size_mm > 0.0)) return fail("size_mm must be > 0, got " + std::to_string(size_mm));
  if (!(min_separation_mm >= 0.0 && min_distance_gap_mm >= 0.0))
    return fail("min_separation_mm and min_distance_gap_mm must be >= 0");
  if (!(min_frequency_hz > 0.0 && max_frequency_hz >= min_frequency_hz))
    return fail("frequencies must satisfy 0 < min_frequency_hz <= max_frequency_hz");
  if (!(max_angle_rad >= 0.0))
    return fail("max_angle_rad must be >= 0, got " + std::to_string(max_angle_rad));
  if (num_harmonics < 1 || num_harmonics > 16)
    return fail("num_harmonics must be in [1, 16], got " + std::to_string(num_harmonics));
  return true;
}

std::optional<PointsX3> RandomPolyhedron(Xorshift64Star& rng, int n, double size_mm,
                                         double min_separation_mm, double min_distance_gap_mm,
                                         int max_tries) {
  if (n < 1) return std::nullopt;
  PointsX3 p(n, 3);
  std::vector<double> d;
  for (int attempt = 0; attempt < max_tries; ++attempt) {
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < 3; ++k) p(i, k) = (rng.Uniform() - 0.5) * size_mm;
    d.clear();
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) d.push_back((p.row(i) - p.row(j)).norm());
    std::sort(d.begin(), d.end());
    if (!d.empty() && d.front() < min_separation_mm) continue;
    bool ok = true;
    for (size_t i = 1; i < d.size() && ok; ++i) ok = d[i] - d[i - 1] >= min_distance_gap_mm;
    if (!ok) continue;
    p.rowwise() -= p.colwise().mean();
    return p;
  }
  return std::nullopt;
}

Eigen::Vector3d PolyhedraScene::Harmonics::operator()(double t) const {
  Eigen::Vector3d v = offset;
  for (size_t h = 0; h < amplitude.size(); ++h)
    for (int k = 0; k < 3; ++k)
      v[k] += amplitude[h][k] * std::sin(2.0 * M_PI * frequency_hz[h][k] * t + phase[h][k]);
  return v;
}

PolyhedraScene::Harmonics PolyhedraScene::Draw(Xorshift64Star& rng, const Eigen::Vector3d& offset,
                                               const Eigen::Vector3d& bound) const {
  const int nh = options_.num_harmonics;
  Harmonics h;
  h.offset = offset;
  std::vector<Eigen::Vector3d> raw(nh);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int i = 0; i < nh; ++i) {
    for (int k = 0; k < 3; ++k) raw[i][k] = 0.3 + 0.7 * rng.Uniform();
    sum += raw[i];
  }
  const double scale = 0.6 + 0.3 * rng.Uniform();  // amplitudes sum to <= 0.9 of the bound
  for (int i = 0; i < nh; ++i) {
    h.amplitude.push_back(raw[i].cwiseQuotient(sum).cwiseProduct(bound) * scale);
    Eigen::Vector3d f, ph;
    for (int k = 0; k < 3; ++k) {
      f[k] = options_.min_frequency_hz +
             (options_.max_frequency_hz - options_.min_frequency_hz) * rng.Uniform();
      ph[k] = 2.0 * M_PI * rng.Uniform();
    }
    h.frequency_hz.push_back(f);
    h.phase.push_back(ph);
  }
  return h;
}

PolyhedraScene::PolyhedraScene(const PolyhedraSceneOptions& options, std::vector<PointsX3> shapes)
    : options_(options), shapes_(std::move(shapes)) {
  std::string why;
  if (!options.Check(&why)) throw std::invalid_argument("PolyhedraScene: " + why);
  Xorshift64Star rng(StreamSeed(options.seed, 0x5CE4E));
  if (shapes_.empty()) {
    for (int b = 0; b < options.num_bodies; ++b) {
      const int span = options.max_markers_per_body - options.min_markers_per_body + 1;
      const int n = options.min_markers_per_body + static_cast<int>(rng.Next() % span);
      auto p = RandomPolyhedron(rng, n, options.size_mm, options.min_separation_mm,
                                options.min_distance_gap_mm);
      if (!p)
        throw std::invalid_argument(
            "PolyhedraScene: no asymmetric " + std::to_string(n) + "-marker polyhedron of size " +
            std::to_string(options.size_mm) + " mm found (relax min_distance_gap_mm)");
      shapes_.push_back(*p);
    }
  }
  const Eigen::Vector3d half = 0.5 * (options.volume_max_mm - options.volume_min_mm);
  const Eigen::Vector3d mid = 0.5 * (options.volume_max_mm + options.volume_min_mm);
  auto centre_offset = [&]() {
    Eigen::Vector3d o;
    for (int k = 0; k < 3; ++k) o[k] = mid[k] + 0.1 * (2.0 * rng.Uniform() - 1.0) * half[k];
    return o;
  };
  for (size_t b = 0; b < shapes_.size(); ++b) {
    if (shapes_[b].rows() < 1)
      throw std::invalid_argument("PolyhedraScene: shape " + std::to_string(b) + " is empty");
    // Offsets within 10 % of the half-extent and amplitudes summing to <= 0.9 of the remaining
    // 0.9 half-extent keep the centre inside the box.
    centre_.push_back(Draw(rng, centre_offset(), 0.9 * half));
    rotation_.push_back(
        Draw(rng, Eigen::Vector3d::Zero(), Eigen::Vector3d::Constant(options.max_angle_rad / 0.9)));
    for (Eigen::Index j = 0; j < shapes_[b].rows(); ++j) {
      labels_.push_back("B" + std::to_string(b) + "_M" + std::to_string(j));
      body_of_marker_.push_back(static_cast<int>(b));
    }
  }
  for (int d = 0; d < options.num_distractors; ++d) {
    distractors_.push_back(Draw(rng, centre_offset(), 0.9 * half));
    labels_.push_back("D" + std::to_string(d));
    body_of_marker_.push_back(-1);
  }
}

Rigidd PolyhedraScene::WorldFromBody(int body, double t_s) const {
  const Eigen::Vector3d aa = rotation_.at(body)(t_s);
  Rigidd r;
  r.R = RotationFromAngleAxis(aa.data());
  r.t = centre_.at(body)(t_s);
  return r;
}

void PolyhedraScene::Positions(double t_s, PointsX3* points) const {
  points->resize(num_markers(), 3);
  Eigen::Index row = 0;
  for (int b = 0; b < num_bodies(); ++b) {
    const Rigidd w = WorldFromBody(b, t_s);
    for (Eigen::Index j = 0; j < shapes_[b].rows(); ++j)
      points->row(row++) = (w * Eigen::Vector3d(shapes_[b].row(j).transpose())).transpose();
  }
  for (const Harmonics& d : distractors_) points->row(row++) = d(t_s).transpose();
}

}  // namespace ptm::sim
