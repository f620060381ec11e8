#include "ptm/label/body_model.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include <Eigen/Geometry>
#include <Eigen/SVD>

namespace ptm::label {

double PlanarSpread(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 3) return 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : points) centroid += p;
  centroid /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) cov += (p - centroid) * (p - centroid).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov);
  const Eigen::Vector3d s = svd.singularValues().cwiseSqrt();
  return s(0) > 0 ? s(1) / s(0) : 0.0;
}

double LogMatrixFisherNormalizer(double kappa) {
  if (!(kappa > 0.0)) return 0.0;
  if (kappa <= 50.0) return std::log(std::cyl_bessel_i(0.0, kappa) - std::cyl_bessel_i(1.0, kappa));
  // Hankel's expansion of I_0 - I_1 (error < 1e-6 nats from kappa = 50).
  const double z = 1.0 / kappa;
  return kappa - 0.5 * std::log(2.0 * M_PI * kappa) +
         std::log(z * (0.5 + z * (3.0 / 16.0 + z * (45.0 / 256.0 + z * (525.0 / 2048.0)))));
}

double PoseLogPrior(const PartModel& part, const Eigen::Matrix3d& world_from_part_R, const Eigen::Vector3d& up) {
  const double k = part.up_kappa;
  if (!(k > 0.0)) return 0.0;
  const double cos_angle = part.up_local.dot(world_from_part_R.transpose() * up);
  // log(k / sinh k), written to neither overflow for a large k nor lose digits for a small one.
  const double log_norm = k < 1e-4 ? -k * k / 6.0 : std::log(2.0 * k) - k - std::log1p(-std::exp(-2.0 * k));
  return log_norm + k * cos_angle;
}

double RelativeRotationLogPrior(const LinkModel& link, const Eigen::Matrix3d& Ra, const Eigen::Matrix3d& Rb) {
  const double k = link.rel_kappa;
  if (!(k > 0.0)) return 0.0;
  const Eigen::Vector4d& q = link.rel_rotation;
  const Eigen::Matrix3d mean = Eigen::Quaterniond(q(0), q(1), q(2), q(3)).normalized().toRotationMatrix();
  // tr(M^T Ra^T Rb) = sum of the elementwise product of (Ra M) and Rb.
  const double trace = (Ra * mean).cwiseProduct(Rb).sum();
  const double cos_angle = std::clamp(0.5 * (trace - 1.0), -1.0, 1.0);
  return k * cos_angle - LogMatrixFisherNormalizer(k);
}

namespace {

bool IsUnit(const Eigen::Vector3d& v) { return v.allFinite() && std::abs(v.norm() - 1.0) <= 1e-3; }

std::string MarkerName(const BodyModel& m, int idx) {
  if (idx >= 0 && idx < m.num_markers()) return "'" + m.marker_names[idx] + "'";
  return "#" + std::to_string(idx);
}

bool Fail(std::string* why, const std::string& msg) {
  if (why) *why = msg;
  return false;
}

bool PartHas(const PartModel& part, int marker) {
  for (int m : part.markers)
    if (m == marker) return true;
  return false;
}

}  // namespace

bool BodyModel::IsValid(std::string* why) const {
  std::unordered_map<std::string, int> names;
  for (int i = 0; i < num_markers(); ++i) {
    if (marker_names[i].empty()) return Fail(why, "marker #" + std::to_string(i) + " has an empty name");
    if (!names.emplace(marker_names[i], i).second)
      return Fail(why, "duplicate marker name '" + marker_names[i] + "'");
  }
  if (parts.empty()) return Fail(why, "body model has no parts");
  if (!IsUnit(up)) return Fail(why, "body model: up must be a unit vector");
  std::vector<int> in_part(num_markers(), 0);
  std::set<std::string> part_names;
  for (const PartModel& part : parts) {
    const std::string pn = "part '" + part.name + "'";
    if (part.name.empty()) return Fail(why, "a part has an empty name");
    if (!part_names.insert(part.name).second) return Fail(why, "duplicate " + pn);
    if (part.markers.size() != part.local_mm.size())
      return Fail(why, pn + ": " + std::to_string(part.markers.size()) + " markers but " +
                           std::to_string(part.local_mm.size()) + " coordinates");
    if (part.markers.size() < 3)
      return Fail(why, pn + " has " + std::to_string(part.markers.size()) +
                           " markers; a rigid part needs at least 3");
    if (!(part.tolerance_mm > 0.0))
      return Fail(why, pn + ": tolerance_mm must be > 0, got " + std::to_string(part.tolerance_mm));
    if (!part.marker_tolerance_mm.empty()) {
      if (part.marker_tolerance_mm.size() != part.markers.size())
        return Fail(why, pn + ": " + std::to_string(part.marker_tolerance_mm.size()) + " marker tolerances for " +
                             std::to_string(part.markers.size()) + " markers");
      for (size_t k = 0; k < part.markers.size(); ++k)
        if (!(part.marker_tolerance_mm[k] > 0.0))
          return Fail(why, pn + ": marker " + MarkerName(*this, part.markers[k]) + " has tolerance " +
                               std::to_string(part.marker_tolerance_mm[k]) + " mm; must be > 0");
    }
    if (!part.marker_sigma_mm.empty()) {
      if (part.marker_sigma_mm.size() != part.markers.size())
        return Fail(why, pn + ": " + std::to_string(part.marker_sigma_mm.size()) + " marker sigmas for " +
                             std::to_string(part.markers.size()) + " markers");
      for (size_t k = 0; k < part.markers.size(); ++k)
        if (!(std::isfinite(part.marker_sigma_mm[k]) && part.marker_sigma_mm[k] > 0.0))
          return Fail(why, pn + ": marker " + MarkerName(*this, part.markers[k]) + " has marker_sigma_mm " +
                               std::to_string(part.marker_sigma_mm[k]) + "; must be > 0");
    }
    if (!part.marker_seen.empty()) {
      if (part.marker_seen.size() != part.markers.size())
        return Fail(why, pn + ": " + std::to_string(part.marker_seen.size()) + " marker_seen values for " +
                             std::to_string(part.markers.size()) + " markers");
      for (size_t k = 0; k < part.markers.size(); ++k)
        if (!(part.marker_seen[k] >= 0.0 && part.marker_seen[k] <= 1.0))
          return Fail(why, pn + ": marker " + MarkerName(*this, part.markers[k]) + " has marker_seen " +
                               std::to_string(part.marker_seen[k]) + "; must be in [0, 1]");
    }
    if (!(std::isfinite(part.up_kappa) && part.up_kappa >= 0.0))
      return Fail(why, pn + ": up_kappa must be >= 0, got " + std::to_string(part.up_kappa));
    if (part.up_kappa > 0.0 ? !IsUnit(part.up_local) : !part.up_local.allFinite())
      return Fail(why, pn + ": up_local must be a unit vector when up_kappa > 0");
    std::set<int> seen;
    for (size_t k = 0; k < part.markers.size(); ++k) {
      const int m = part.markers[k];
      if (m < 0 || m >= num_markers()) return Fail(why, pn + ": unknown marker " + MarkerName(*this, m));
      if (!seen.insert(m).second) return Fail(why, pn + ": marker " + MarkerName(*this, m) + " listed twice");
      if (!part.local_mm[k].allFinite())
        return Fail(why, pn + ": marker " + MarkerName(*this, m) + " has non-finite coordinates");
      in_part[m] = 1;
    }
    for (size_t a = 0; a < part.markers.size(); ++a)
      for (size_t b = a + 1; b < part.markers.size(); ++b)
        if ((part.local_mm[a] - part.local_mm[b]).norm() < 1e-6)
          return Fail(why, pn + ": markers " + MarkerName(*this, part.markers[a]) + " and " +
                               MarkerName(*this, part.markers[b]) + " coincide");
    // Collinear vertices leave the rotation about their line undetermined.
    double size = 0.0;
    for (size_t a = 0; a < part.markers.size(); ++a)
      for (size_t b = a + 1; b < part.markers.size(); ++b)
        size = std::max(size, (part.local_mm[a] - part.local_mm[b]).norm());
    if (PlanarSpread(part.local_mm) * size < 0.5 || PlanarSpread(part.local_mm) < 0.02) {
      std::ostringstream os;
      os << pn << ": markers";
      for (int m : part.markers) os << " " << MarkerName(*this, m);
      os << " are collinear";
      return Fail(why, os.str());
    }
  }
  auto check_band = [&](const std::string& ctx, double lo, double hi) {
    if (!(lo >= 0.0 && hi >= lo)) {
      std::ostringstream os;
      os << ctx << ": invalid band [" << lo << ", " << hi << "] mm";
      return Fail(why, os.str());
    }
    return true;
  };
  for (const LinkModel& link : links) {
    if (link.part_a < 0 || link.part_a >= num_parts() || link.part_b < 0 || link.part_b >= num_parts())
      return Fail(why, "link refers to unknown part #" +
                           std::to_string(link.part_a < 0 || link.part_a >= num_parts() ? link.part_a : link.part_b));
    if (link.part_a == link.part_b) return Fail(why, "link joins part '" + parts[link.part_a].name + "' to itself");
    const PartModel& pa = parts[link.part_a];
    const PartModel& pb = parts[link.part_b];
    const std::string ctx = "link '" + pa.name + "'-'" + pb.name + "'";
    for (const LinkBand& band : link.bands) {
      if (!PartHas(pa, band.marker_a))
        return Fail(why, ctx + ": marker " + MarkerName(*this, band.marker_a) + " is not in part '" + pa.name + "'");
      if (!PartHas(pb, band.marker_b))
        return Fail(why, ctx + ": marker " + MarkerName(*this, band.marker_b) + " is not in part '" + pb.name + "'");
      if (!check_band(ctx + " band " + MarkerName(*this, band.marker_a) + "-" + MarkerName(*this, band.marker_b),
                      band.min_mm, band.max_mm))
        return false;
    }
    for (const LinkJoint& joint : link.joints) {
      if (!(joint.local_a.allFinite() && joint.local_b.allFinite()))
        return Fail(why, ctx + ": joint has non-finite coordinates");
      if (!(std::isfinite(joint.tolerance_mm) && joint.tolerance_mm > 0.0)) {
        std::ostringstream os;
        os << ctx << ": joint tolerance_mm must be > 0, got " << joint.tolerance_mm;
        return Fail(why, os.str());
      }
      if (!(std::isfinite(joint.sigma_mm) && joint.sigma_mm >= 0.0)) {
        std::ostringstream os;
        os << ctx << ": joint sigma_mm must be >= 0, got " << joint.sigma_mm;
        return Fail(why, os.str());
      }
    }
    if (!(std::isfinite(link.rel_kappa) && link.rel_kappa >= 0.0)) {
      std::ostringstream os;
      os << ctx << ": rel_kappa must be >= 0, got " << link.rel_kappa;
      return Fail(why, os.str());
    }
    if (!link.rel_rotation.allFinite() ||
        (link.rel_kappa > 0.0 && std::abs(link.rel_rotation.norm() - 1.0) > 1e-3))
      return Fail(why, ctx + ": rel_rotation must be a unit quaternion (w, x, y, z) when rel_kappa > 0");
  }
  std::vector<int> is_extra(num_markers(), 0);
  for (const ExtraModel& extra : extras) {
    if (extra.marker < 0 || extra.marker >= num_markers())
      return Fail(why, "extra refers to unknown marker " + MarkerName(*this, extra.marker));
    const std::string ctx = "extra " + MarkerName(*this, extra.marker);
    if (in_part[extra.marker]) return Fail(why, ctx + " is also in a rigid part");
    if (is_extra[extra.marker]) return Fail(why, ctx + " listed twice");
    is_extra[extra.marker] = 1;
    if (extra.bands.empty()) return Fail(why, ctx + " has no distance bands");
    for (const ExtraBand& band : extra.bands) {
      if (band.part < 0 || band.part >= num_parts())
        return Fail(why, ctx + ": unknown part #" + std::to_string(band.part));
      if (!PartHas(parts[band.part], band.marker))
        return Fail(why, ctx + ": marker " + MarkerName(*this, band.marker) + " is not in part '" +
                             parts[band.part].name + "'");
      if (!check_band(ctx + " band to " + MarkerName(*this, band.marker), band.min_mm, band.max_mm)) return false;
    }
  }
  for (int m = 0; m < num_markers(); ++m)
    if (!in_part[m] && !is_extra[m])
      return Fail(why, "marker " + MarkerName(*this, m) + " is in no part and is not an extra");
  return true;
}

void BodyModel::Check() const {
  std::string why;
  if (!IsValid(&why)) throw std::invalid_argument("invalid body model: " + why);
}

}  // namespace ptm::label
