#include "ptm/label/adapt.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "ptm/label/labeler.h"

namespace ptm::label {

namespace {

// A tolerance that moved by less than this fraction of the fit's is not written again.
constexpr double kApplyFraction = 0.02;

// The spread of a band's distance is never taken below this, mm (reconstruction noise).
constexpr double kBandFloorMm = 0.5;

}  // namespace

bool AdaptOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!(adapt_frames >= 0.0 && adapt_frames <= 1e6))
    return fail("adapt_frames must be in [0, 1e6] (0: off), got " + std::to_string(adapt_frames));
  if (adapt_frames > 0.0 && adapt_frames < 1.0)
    return fail("adapt_frames must be 0 (off) or >= 1 frame, got " + std::to_string(adapt_frames));
  if (!(max_part_factor >= 1.0 && max_part_factor <= 10.0))
    return fail("max_part_factor must be in [1, 10], got " + std::to_string(max_part_factor));
  if (!(max_link_factor >= 1.0 && max_link_factor <= 10.0))
    return fail("max_link_factor must be in [1, 10], got " + std::to_string(max_link_factor));
  return true;
}

void AdaptOptions::Check() const {
  std::string why;
  if (!IsValid(&why)) throw std::invalid_argument("invalid adaptation options: " + why);
}

void ScalePartTolerances(const CompiledPart& from, double factor, CompiledPart* to) {
  const float f = static_cast<float>(factor);
  to->tolerance = from.tolerance * f;
  for (size_t v = 0; v < from.vertex_tolerance.size(); ++v) to->vertex_tolerance[v] = from.vertex_tolerance[v] * f;
  for (size_t t = 0; t < from.triangles.size(); ++t) {
    to->triangles[t].t_ab = from.triangles[t].t_ab * f;
    to->triangles[t].t_ac = from.triangles[t].t_ac * f;
    to->triangles[t].t_bc = from.triangles[t].t_bc * f;
  }
}

ToleranceAdapter::ToleranceAdapter(const CompiledBody& fit, const AdaptOptions& options)
    : fit_(fit), options_(options) {
  options_.Check();
  alpha_ = options_.adapt_frames > 0.0 ? 1.0 / options_.adapt_frames : 0.0;
  Reset();
}

void ToleranceAdapter::Reset() {
  const int np = static_cast<int>(fit_.parts.size());
  const double k = kTolerancePerRms;
  r2_.assign(np, {});
  band_.assign(np, {});
  gap2_.assign(np, {});
  for (int p = 0; p < np; ++p) {
    for (float t : fit_.parts[p].vertex_tolerance) r2_[p].push_back((t / k) * (t / k));
    for (const CompiledBody::LinkRef& l : fit_.links[p]) {
      const double half = 0.5 * (l.max_mm - l.min_mm);
      band_[p].push_back({0.5 * (l.min_mm + l.max_mm), (half / k) * (half / k)});
    }
    for (const CompiledBody::JointRef& j : fit_.joints[p]) gap2_[p].push_back((j.tolerance_mm / k) * (j.tolerance_mm / k));
  }
  num_updates_ = 0;
  Recompute();
  fit_flat_ = flat_;
  changed_ = applied_ != flat_;
}

void ToleranceAdapter::Update(const double* xyz, int n, const LabelResult& result) {
  const int np = static_cast<int>(fit_.parts.size());
  if (alpha_ <= 0.0 || static_cast<int>(result.parts.size()) != np) return;
  marker_row_.assign(fit_.num_markers, -1);
  for (int r = 0; r < n && r < static_cast<int>(result.assignment.size()); ++r) {
    const int a = result.assignment[r];
    if (a >= 0 && a < fit_.num_markers) marker_row_[a] = r;
  }
  // Labeled with no rival: found, no vertex ambiguous, not settled by the prior, not a lone
  // triangle (nothing but its own shape vouches for it).
  confident_.assign(np, 0);
  for (int p = 0; p < np; ++p) {
    const PartResult& pr = result.parts[p];
    const bool lone = pr.isolated && pr.num_found < 4 && !pr.tracked;
    confident_[p] = pr.found && pr.num_ambiguous == 0 && !pr.continued && !lone;
  }
  auto point = [&](int gm) {
    const double* x = xyz + 3 * marker_row_[gm];
    return Eigen::Vector3d(x[0], x[1], x[2]);
  };
  const double a = alpha_;
  const double k = kTolerancePerRms, f = options_.max_part_factor, fl = options_.max_link_factor;
  bool any = false;
  for (int p = 0; p < np; ++p) {
    if (!confident_[p]) continue;
    const CompiledPart& part = fit_.parts[p];
    const RigidTransform& pose = result.parts[p].world_from_part;
    const int rep = Rep(p);
    for (int v = 0; v < part.num_markers; ++v) {
      const int gm = fit_.part_markers[p][v];
      if (marker_row_[gm] < 0) continue;
      const double r2 = (point(gm) - pose * part.local[v]).squaredNorm();
      const double t = fit_.parts[rep].vertex_tolerance[v] / k, lo = t * t, hi = (f * f) * lo;
      double& s = r2_[rep][v];
      s = std::clamp((1.0 - a) * s + a * r2, lo, hi);
      any = true;
    }
    for (size_t i = 0; i < fit_.links[p].size(); ++i) {
      const CompiledBody::LinkRef& l = fit_.links[p][i];
      if (!confident_[l.other_part]) continue;
      const int ga = fit_.part_markers[p][l.local], gb = fit_.part_markers[l.other_part][l.other_local];
      if (marker_row_[ga] < 0 || marker_row_[gb] < 0) continue;
      const double d = (point(ga) - point(gb)).norm();
      const double c = 0.5 * (l.min_mm + l.max_mm), half = 0.5 * (l.max_mm - l.min_mm);
      Band& b = band_[p][i];
      const double dev = d - b.mean;
      b.mean = std::clamp(b.mean + a * dev, c - fl * half, c + fl * half);
      const double floor = std::max(kBandFloorMm, half / k);
      b.var = std::clamp((1.0 - a) * (b.var + a * dev * dev), floor * floor, (fl * half / k) * (fl * half / k));
      any = true;
    }
    for (size_t i = 0; i < fit_.joints[p].size(); ++i) {
      const CompiledBody::JointRef& j = fit_.joints[p][i];
      if (!confident_[j.other_part]) continue;
      const double g2 = (pose * j.local - result.parts[j.other_part].world_from_part * j.other_local).squaredNorm();
      const double lo = (j.tolerance_mm / k) * (j.tolerance_mm / k);
      gap2_[p][i] = std::clamp((1.0 - a) * gap2_[p][i] + a * g2, lo, (fl * fl) * lo);
      any = true;
    }
  }
  if (!any) return;
  ++num_updates_;
  Recompute();
  for (size_t i = 0; i < flat_.size() && !changed_; ++i)
    changed_ = std::abs(flat_[i] - applied_[i]) > kApplyFraction * fit_flat_[i];
}

void ToleranceAdapter::Recompute() {
  const int np = static_cast<int>(fit_.parts.size());
  const double k = kTolerancePerRms, f = options_.max_part_factor, fl = options_.max_link_factor;
  vertex_tol_.assign(np, {});
  part_tol_.assign(np, 0.0f);
  band_lo_.assign(np, {});
  band_hi_.assign(np, {});
  joint_tol_.assign(np, {});
  flat_.clear();
  for (int p = 0; p < np; ++p) {
    const CompiledPart& part = fit_.parts[p];
    const int rep = Rep(p);
    double widest = part.tolerance;
    for (int v = 0; v < part.num_markers; ++v) {
      const double fit = part.vertex_tolerance[v];
      const double t = std::clamp(k * std::sqrt(r2_[rep][v]), fit, f * fit);
      vertex_tol_[p].push_back(static_cast<float>(t));
      widest = std::max(widest, t);
      flat_.push_back(t);
    }
    part_tol_[p] = static_cast<float>(std::min(widest, f * part.tolerance));
    flat_.push_back(part_tol_[p]);
    for (size_t i = 0; i < fit_.links[p].size(); ++i) {
      const CompiledBody::LinkRef& l = fit_.links[p][i];
      const double c = 0.5 * (l.min_mm + l.max_mm), half = 0.5 * (l.max_mm - l.min_mm);
      const Band& b = band_[p][i];
      const double sd = std::sqrt(b.var);
      band_lo_[p].push_back(static_cast<float>(std::clamp(b.mean - k * sd, c - fl * half, double(l.min_mm))));
      band_hi_[p].push_back(static_cast<float>(std::clamp(b.mean + k * sd, double(l.max_mm), c + fl * half)));
      flat_.push_back(band_lo_[p].back());
      flat_.push_back(band_hi_[p].back());
    }
    for (size_t i = 0; i < fit_.joints[p].size(); ++i) {
      const double fit = fit_.joints[p][i].tolerance_mm;
      joint_tol_[p].push_back(std::clamp(k * std::sqrt(gap2_[p][i]), fit, fl * fit));
      flat_.push_back(joint_tol_[p].back());
    }
  }
  if (applied_.size() != flat_.size()) applied_.assign(flat_.size(), 0.0);
}

void ToleranceAdapter::Apply(CompiledBody* body) {
  const int np = static_cast<int>(fit_.parts.size());
  for (int p = 0; p < np; ++p) {
    const CompiledPart& fit = fit_.parts[p];
    CompiledPart& out = body->parts[p];
    out.tolerance = part_tol_[p];
    for (int v = 0; v < fit.num_markers; ++v) out.vertex_tolerance[v] = vertex_tol_[p][v];
    // An edge's band: the triangle inequality bounds its change by its two vertices' deviations
    // (EdgeTolerance), never below the fit's nor beyond max_part_factor times it.
    for (size_t t = 0; t < fit.triangles.size(); ++t) {
      const TriangleSpec& ft = fit.triangles[t];
      TriangleSpec& ot = out.triangles[t];
      auto edge = [&](float fit_tol, int a, int b) {
        const double want = std::min<double>(out.tolerance, out.vertex_tolerance[a] + out.vertex_tolerance[b]);
        return static_cast<float>(std::clamp<double>(want, fit_tol, options_.max_part_factor * fit_tol));
      };
      ot.t_ab = edge(ft.t_ab, ft.a, ft.b);
      ot.t_ac = edge(ft.t_ac, ft.a, ft.c);
      ot.t_bc = edge(ft.t_bc, ft.b, ft.c);
    }
    for (size_t i = 0; i < fit_.links[p].size(); ++i) {
      body->links[p][i].min_mm = band_lo_[p][i];
      body->links[p][i].max_mm = band_hi_[p][i];
    }
    for (size_t i = 0; i < fit_.joints[p].size(); ++i) body->joints[p][i].tolerance_mm = joint_tol_[p][i];
  }
  applied_ = flat_;
  changed_ = false;
}

double ToleranceAdapter::vertex_tolerance(int part, int vertex) const { return vertex_tol_.at(part).at(vertex); }
double ToleranceAdapter::part_tolerance(int part) const { return part_tol_.at(part); }
float ToleranceAdapter::band_min(int part, int i) const { return band_lo_.at(part).at(i); }
float ToleranceAdapter::band_max(int part, int i) const { return band_hi_.at(part).at(i); }
double ToleranceAdapter::joint_tolerance(int part, int i) const { return joint_tol_.at(part).at(i); }

}  // namespace ptm::label
