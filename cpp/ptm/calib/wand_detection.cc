// Step 1 of the wand calibration, detection: the wand model's check and the search for the wand
// among one camera's centroids by its projective invariants (wand_calibration.h).
#include <algorithm>
#include <cmath>
#include <set>

#include "ptm/calib/wand_calibration.h"

namespace ptm {

namespace {

// Cross-ratio of four positions on a line, (c - a)(d - b) / ((c - b)(d - a)).
double CrossRatio(double a, double b, double c, double d) {
  return (c - a) * (d - b) / ((c - b) * (d - a));
}

// The two invariants of a wand read in this order: ratio |12|/|13| (3 markers) or the
// cross-ratios of (1234) and (2345) (5 markers).
std::vector<double> WandInvariants(const std::vector<double>& s) {
  if (s.size() == 3) return {(s[1] - s[0]) / (s[2] - s[0])};
  return {CrossRatio(s[0], s[1], s[2], s[3]), CrossRatio(s[1], s[2], s[3], s[4])};
}

}  // namespace

bool WandModel::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = "wand: " + m;
    return false;
  };
  if (num_markers() != 3 && num_markers() != 5) {
    return fail("needs 3 or 5 marker offsets, got " + std::to_string(num_markers()));
  }
  for (int i = 0; i < num_markers(); ++i) {
    if (!std::isfinite(offsets_mm[i])) return fail("offset " + std::to_string(i) + " is not finite");
    if (i > 0 && !(offsets_mm[i] > offsets_mm[i - 1] + 1.0)) {
      return fail("offsets must increase by more than 1 mm (offset " + std::to_string(i) + ")");
    }
  }
  const std::vector<double> inv = WandInvariants(offsets_mm);
  if (inv.size() == 1 && std::abs(inv[0] - 0.5) < 0.1) {
    return fail("the middle marker is too near the centre (ratio " + std::to_string(inv[0]) +
                "): the wand's two ends cannot be told apart");
  }
  if (inv.size() == 2 && std::abs(inv[0] - inv[1]) < 0.1 * std::abs(inv[0])) {
    return fail("the spacing is symmetric (cross-ratios " + std::to_string(inv[0]) + ", " +
                std::to_string(inv[1]) + "): the wand's two ends cannot be told apart");
  }
  return true;
}

bool WandDetectionOptions::Check(std::string* why) const {
  if (!(max_line_distance_px > 0)) {
    if (why) *why = "max_line_distance_px must be > 0";
    return false;
  }
  if (!(max_ratio_error > 0)) {
    if (why) *why = "max_ratio_error must be > 0";
    return false;
  }
  if (max_centroids < 3) {
    if (why) *why = "max_centroids must be >= 3";
    return false;
  }
  return true;
}

std::optional<PointsX2> DetectWand(const PointsX2& centroids, const WandModel& wand,
                                   const WandDetectionOptions& options) {
  const int n = static_cast<int>(centroids.rows());
  const int K = wand.num_markers();
  if (n < K || n > options.max_centroids || (K != 3 && K != 5)) return std::nullopt;
  const std::vector<double> expected = WandInvariants(wand.offsets_mm);
  std::optional<PointsX2> found;
  std::set<std::vector<int>> found_sets;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      if (i == j) continue;
      const Eigen::Vector2d a = centroids.row(i).transpose(), b = centroids.row(j).transpose();
      const Eigen::Vector2d ab = b - a;
      const double len = ab.norm();
      if (!(len > 4.0)) continue;
      const Eigen::Vector2d u = ab / len;
      std::vector<std::pair<double, int>> inner;
      for (int m = 0; m < n; ++m) {
        if (m == i || m == j) continue;
        const Eigen::Vector2d am = centroids.row(m).transpose() - a;
        const double t = am.dot(u);
        const double dist = std::abs(am.x() * u.y() - am.y() * u.x());
        if (t > 0 && t < len && dist <= options.max_line_distance_px) inner.push_back({t, m});
      }
      if (static_cast<int>(inner.size()) != K - 2) continue;
      std::sort(inner.begin(), inner.end());
      std::vector<double> pos{0.0};
      std::vector<int> idx{i};
      for (const auto& [t, m] : inner) {
        pos.push_back(t);
        idx.push_back(m);
      }
      pos.push_back(len);
      idx.push_back(j);
      const std::vector<double> got = WandInvariants(pos);
      bool ok = true;
      for (size_t q = 0; q < got.size(); ++q) {
        const double scale = K == 3 ? 1.0 : std::abs(expected[q]);
        ok = ok && std::abs(got[q] - expected[q]) <= options.max_ratio_error * scale;
      }
      if (!ok) continue;
      std::vector<int> key = idx;
      std::sort(key.begin(), key.end());
      if (!found_sets.insert(key).second) return std::nullopt;  // both readings fit: ambiguous
      if (found_sets.size() > 1) return std::nullopt;           // two wands
      PointsX2 out(K, 2);
      for (int k = 0; k < K; ++k) out.row(k) = centroids.row(idx[k]);
      found = out;
    }
  }
  return found;
}

}  // namespace ptm
