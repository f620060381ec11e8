#include "ptm/label/compile_body.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace ptm::label {

CompiledBody CompileBody(const BodyModel& model, int max_triangles) {
  model.Check();
  CompiledBody body;
  body.num_markers = model.num_markers();
  const int np = model.num_parts();
  body.parts.resize(np);
  body.part_markers.resize(np);
  body.shared.resize(np);
  body.links.resize(np);
  body.joints.resize(np);
  for (int p = 0; p < np; ++p) {
    const PartModel& part = model.parts[p];
    CompiledPart& cp = body.parts[p];
    cp.num_markers = static_cast<int>(part.markers.size());
    cp.tolerance = static_cast<float>(part.tolerance_mm);
    cp.local = part.local_mm;
    cp.vertex_tolerance.resize(cp.num_markers);
    for (int v = 0; v < cp.num_markers; ++v)
      cp.vertex_tolerance[v] =
          static_cast<float>(part.marker_tolerance_mm.empty() ? part.tolerance_mm : part.marker_tolerance_mm[v]);
    cp.triangles = RankTriangles(part, max_triangles);
    body.part_markers[p] = part.markers;
  }
  body.shared_marker.assign(body.num_markers, 0);
  {
    std::vector<int> count(body.num_markers, 0);
    for (const PartModel& part : model.parts)
      for (int mk : part.markers) ++count[mk];
    for (int mk = 0; mk < body.num_markers; ++mk) body.shared_marker[mk] = count[mk] > 1;
  }
  auto local_of = [&](int p, int marker) {
    const auto& pm = body.part_markers[p];
    return static_cast<int>(std::find(pm.begin(), pm.end(), marker) - pm.begin());
  };
  for (int p = 0; p < np; ++p)
    for (int q = 0; q < np; ++q) {
      if (p == q) continue;
      for (int v = 0; v < body.parts[p].num_markers; ++v) {
        const int w = local_of(q, body.part_markers[p][v]);
        if (w < body.parts[q].num_markers) body.shared[p].push_back({v, q, w});
      }
    }
  for (const LinkModel& link : model.links)
    for (const LinkBand& band : link.bands) {
      const int va = local_of(link.part_a, band.marker_a);
      const int vb = local_of(link.part_b, band.marker_b);
      const float lo = static_cast<float>(band.min_mm), hi = static_cast<float>(band.max_mm);
      const double slack = kBandSlackMm + 0.25 * (band.max_mm - band.min_mm);
      double reject_lo = band.min_mm - slack, reject_hi = band.max_mm + slack;
      const double fslack = kBandSlackMm + 0.25 * (hi - lo);  // of the stored (float) band
      const double corroborate_lo = lo - fslack, corroborate_hi = hi + fslack;
      // A pinning joint: the markers lie at fixed distances ra, rb from it, so in any posture
      // |a - b| is within [|ra - rb|, ra + rb], +- the joint's and the markers' tolerances.
      for (const LinkJoint& joint : link.joints) {
        if (joint.tolerance_mm > kPinningJointMm) continue;
        const double ra = (body.parts[link.part_a].local[va] - joint.local_a).norm();
        const double rb = (body.parts[link.part_b].local[vb] - joint.local_b).norm();
        const double loose = joint.tolerance_mm + body.parts[link.part_a].vertex_tolerance[va] +
                             body.parts[link.part_b].vertex_tolerance[vb];
        reject_lo = std::min(reject_lo, std::abs(ra - rb) - loose);
        reject_hi = std::max(reject_hi, ra + rb + loose);
      }
      const float rlo = static_cast<float>(reject_lo), rhi = static_cast<float>(reject_hi);
      body.links[link.part_a].push_back({link.part_b, va, vb, lo, hi, rlo, rhi, corroborate_lo, corroborate_hi});
      body.links[link.part_b].push_back({link.part_a, vb, va, lo, hi, rlo, rhi, corroborate_lo, corroborate_hi});
    }
  for (const LinkModel& link : model.links)
    for (const LinkJoint& joint : link.joints) {
      body.joints[link.part_a].push_back({link.part_b, joint.local_a, joint.local_b, joint.tolerance_mm});
      body.joints[link.part_b].push_back({link.part_a, joint.local_b, joint.local_a, joint.tolerance_mm});
    }
  body.neighbours.resize(np);
  for (const LinkModel& link : model.links) {
    if (link.bands.empty() && link.joints.empty()) continue;
    for (auto [p, q] : {std::pair{link.part_a, link.part_b}, std::pair{link.part_b, link.part_a}}) {
      auto& nb = body.neighbours[p];
      if (std::find(nb.begin(), nb.end(), q) == nb.end()) nb.push_back(q);
    }
  }
  body.constrained = body.neighbours;
  for (int p = 0; p < np; ++p)
    for (const CompiledBody::SharedRef& sh : body.shared[p]) {
      auto& cs = body.constrained[p];
      if (std::find(cs.begin(), cs.end(), sh.other_part) == cs.end()) cs.push_back(sh.other_part);
    }
  std::vector<char> free(np, 1);  // no links, shared markers or extras
  for (int p = 0; p < np; ++p) free[p] = body.links[p].empty() && body.joints[p].empty() && body.shared[p].empty();
  for (const ExtraModel& extra : model.extras)
    for (const ExtraBand& band : extra.bands) free[band.part] = 0;
  auto identical = [&](int p, int q) {
    if (body.parts[q].num_markers != body.parts[p].num_markers || body.parts[q].tolerance != body.parts[p].tolerance ||
        body.parts[q].vertex_tolerance != body.parts[p].vertex_tolerance)
      return false;
    for (int v = 0; v < body.parts[p].num_markers; ++v)
      if ((body.parts[p].local[v] - body.parts[q].local[v]).norm() >= 1e-9) return false;
    return true;
  };
  body.search_class.assign(np, -1);
  for (int p = 0; p < np; ++p)
    for (int q = 0; q < p && body.search_class[p] < 0; ++q)
      if (body.search_class[q] < 0 && identical(p, q)) body.search_class[p] = q;
  // Look-alikes: a ranked triangle of part p that also fits three vertices of another part q
  // (identical parts excepted: their searches are one and the same).
  for (int p = 0; p < np; ++p) {
    CompiledPart& cp = body.parts[p];
    for (int q = 0; q < np && !cp.has_lookalike; ++q) {
      const int cls_p = body.search_class[p] >= 0 ? body.search_class[p] : p;
      const int cls_q = body.search_class[q] >= 0 ? body.search_class[q] : q;
      if (q == p || cls_p == cls_q) continue;
      const std::vector<Eigen::Vector3d>& lq = body.parts[q].local;
      const int mq = static_cast<int>(lq.size());
      for (const TriangleSpec& t : cp.triangles) {
        for (int a = 0; a < mq && !cp.has_lookalike; ++a)
          for (int b = 0; b < mq && !cp.has_lookalike; ++b) {
            if (b == a || std::abs((lq[a] - lq[b]).norm() - t.d_ab) > t.t_ab) continue;
            for (int c = 0; c < mq && !cp.has_lookalike; ++c)
              cp.has_lookalike = c != a && c != b && std::abs((lq[a] - lq[c]).norm() - t.d_ac) <= t.t_ac &&
                                 std::abs((lq[b] - lq[c]).norm() - t.d_bc) <= t.t_bc;
          }
        if (cp.has_lookalike) break;
      }
    }
  }
  body.symmetry_class.assign(np, -1);
  for (int p = 0; p < np; ++p) {
    if (!free[p]) continue;
    for (int q = 0; q < p && body.symmetry_class[p] < 0; ++q) {
      if (!free[q] || body.symmetry_class[q] >= 0 || body.parts[q].num_markers != body.parts[p].num_markers ||
          body.parts[q].tolerance != body.parts[p].tolerance ||
          body.parts[q].vertex_tolerance != body.parts[p].vertex_tolerance)
        continue;
      bool same = true;
      for (int v = 0; v < body.parts[p].num_markers && same; ++v)
        same = (body.parts[p].local[v] - body.parts[q].local[v]).norm() < 1e-9;
      if (same) body.symmetry_class[p] = q;
    }
  }
  // Identical subjects: the linked groups of >= 2 parts (connected through links, joints or
  // shared markers), compared part by part in index order.
  {
    std::vector<int> group(np, -1);
    std::vector<std::vector<int>> groups;
    for (int p = 0; p < np; ++p) {
      if (group[p] >= 0) continue;
      std::vector<int> members{p}, stack{p};
      group[p] = static_cast<int>(groups.size());
      while (!stack.empty()) {
        const int a = stack.back();
        stack.pop_back();
        for (int b : body.constrained[a])
          if (group[b] < 0) {
            group[b] = group[p];
            members.push_back(b);
            stack.push_back(b);
          }
      }
      std::sort(members.begin(), members.end());
      groups.push_back(std::move(members));
    }
    auto congruent = [&](const std::vector<int>& ga, const std::vector<int>& gb) {
      if (ga.size() != gb.size() || ga.size() < 2) return false;
      std::vector<int> to(np, -1);
      for (size_t i = 0; i < ga.size(); ++i) to[ga[i]] = gb[i];
      for (size_t i = 0; i < ga.size(); ++i) {
        const int p = ga[i], q = gb[i];
        if (!identical(p, q) || body.links[p].size() != body.links[q].size() ||
            body.joints[p].size() != body.joints[q].size() || body.shared[p].size() != body.shared[q].size())
          return false;
        for (size_t k = 0; k < body.links[p].size(); ++k) {
          const auto &lp = body.links[p][k], &lq = body.links[q][k];
          if (to[lp.other_part] != lq.other_part || lp.local != lq.local || lp.other_local != lq.other_local ||
              lp.min_mm != lq.min_mm || lp.max_mm != lq.max_mm)
            return false;
        }
        for (size_t k = 0; k < body.joints[p].size(); ++k) {
          const auto &jp = body.joints[p][k], &jq = body.joints[q][k];
          if (to[jp.other_part] != jq.other_part || (jp.local - jq.local).norm() >= 1e-9 ||
              (jp.other_local - jq.other_local).norm() >= 1e-9 || jp.tolerance_mm != jq.tolerance_mm)
            return false;
        }
      }
      return true;
    };
    for (size_t a = 0; a < groups.size(); ++a)
      for (size_t b = a + 1; b < groups.size(); ++b) {
        if (!congruent(groups[a], groups[b])) continue;
        std::vector<int> swap(body.num_markers);
        for (int mk = 0; mk < body.num_markers; ++mk) swap[mk] = mk;
        for (size_t i = 0; i < groups[a].size(); ++i) {
          const auto &ma = body.part_markers[groups[a][i]], &mb = body.part_markers[groups[b][i]];
          for (size_t v = 0; v < ma.size(); ++v) {
            swap[ma[v]] = mb[v];
            swap[mb[v]] = ma[v];
          }
        }
        body.subject_swaps.push_back(std::move(swap));
      }
  }
  for (const ExtraModel& extra : model.extras) {
    body.extra_marker.push_back(extra.marker);
    std::vector<CompiledBody::ExtraRef> refs;
    for (const ExtraBand& band : extra.bands)
      refs.push_back({band.part, local_of(band.part, band.marker), static_cast<float>(band.min_mm),
                      static_cast<float>(band.max_mm)});
    body.extras.push_back(std::move(refs));
  }
  return body;
}

}  // namespace ptm::label
