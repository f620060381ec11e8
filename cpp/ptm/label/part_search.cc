#include "ptm/label/part_search.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#if defined(__SSE4_1__)
#include <smmintrin.h>
#endif

namespace ptm::label {

double EdgeTolerance(const PartModel& part, int a, int b) {
  if (part.marker_tolerance_mm.empty()) return part.tolerance_mm;
  return std::min(part.tolerance_mm, part.marker_tolerance_mm[a] + part.marker_tolerance_mm[b]);
}

std::vector<TriangleSpec> RankTriangles(const PartModel& part, int max_triangles) {
  const int m = static_cast<int>(part.local_mm.size());
  std::vector<TriangleSpec> out;
  for (int a = 0; a < m; ++a)
    for (int b = a + 1; b < m; ++b)
      for (int c = b + 1; c < m; ++c) {
        const Eigen::Vector3d& A = part.local_mm[a];
        const Eigen::Vector3d& B = part.local_mm[b];
        const Eigen::Vector3d& C = part.local_mm[c];
        const double ab = (B - A).norm(), ac = (C - A).norm(), bc = (C - B).norm();
        const double tol = std::max({EdgeTolerance(part, a, b), EdgeTolerance(part, a, c), EdgeTolerance(part, b, c)});
        const double shortest = std::min({ab, ac, bc});
        const double longest = std::max({ab, ac, bc});
        // Height of the triangle over its longest edge: near-collinear triangles give an unstable frame.
        const double height = (B - A).cross(C - A).norm() / longest;
        // Degenerate triangles give no frame at all; thin ones (height < 2 tol) an unstable one,
        // so they come after every well-shaped triangle.
        if (height < std::max(1.0, 0.02 * longest)) continue;
        const double gap = std::min({std::abs(ab - ac), std::abs(ab - bc), std::abs(ac - bc)});
        TriangleSpec t;
        // Then the most selective bands (smallest edge tolerances), then the longest edges.
        t.score = (height >= 2.0 * tol ? 2e6 : 0.0) + std::min(1.0, gap / (2.0 * tol)) * 1e6 - 10.0 * tol +
                  0.01 * std::min(shortest, height);
        // Orient so that a-b is the longest edge (the range query with the fewest random hits
        // in a body-sized cloud is the most selective one; any edge would be correct).
        int ia = a, ib = b, ic = c;
        if (ac >= ab && ac >= bc) std::swap(ib, ic);
        else if (bc >= ab && bc >= ac) std::swap(ia, ic);
        t.a = ia;
        t.b = ib;
        t.c = ic;
        const Eigen::Vector3d& PA = part.local_mm[ia];
        const Eigen::Vector3d& PB = part.local_mm[ib];
        const Eigen::Vector3d& PC = part.local_mm[ic];
        t.d_ab = static_cast<float>((PB - PA).norm());
        t.d_ac = static_cast<float>((PC - PA).norm());
        t.d_bc = static_cast<float>((PC - PB).norm());
        t.t_ab = static_cast<float>(EdgeTolerance(part, ia, ib));
        t.t_ac = static_cast<float>(EdgeTolerance(part, ia, ic));
        t.t_bc = static_cast<float>(EdgeTolerance(part, ib, ic));
        t.stu.resize(m);
        for (int k = 0; k < m; ++k) t.stu[k] = TriangleCoefficients(PA, PB, PC, part.local_mm[k]);
        out.push_back(std::move(t));
      }
  std::stable_sort(out.begin(), out.end(), [](const TriangleSpec& x, const TriangleSpec& y) { return x.score > y.score; });
  if (max_triangles > 0 && static_cast<int>(out.size()) > max_triangles) out.resize(max_triangles);
  return out;
}

void CandidateSet::Reset(int num_markers) {
  num_markers_ = num_markers;
  candidates_.clear();
  mapping_.clear();
  position_.clear();
  triangle_hits = 0;
  triangles_searched = 0;
}

bool CandidateSet::Add(const Candidate& cand, const int* mapping, const Eigen::Vector3d* position, int max_candidates) {
  const int m = num_markers_;
  for (int c = 0; c < size(); ++c)
    if (std::equal(mapping, mapping + m, this->mapping(c))) return false;
  int pos = size();
  while (pos > 0 && candidates_[pos - 1].score < cand.score) --pos;
  if (pos >= max_candidates) return false;
  candidates_.insert(candidates_.begin() + pos, cand);
  mapping_.insert(mapping_.begin() + static_cast<size_t>(pos) * m, mapping, mapping + m);
  position_.insert(position_.begin() + static_cast<size_t>(pos) * m, position, position + m);
  if (size() > max_candidates) {
    candidates_.pop_back();
    mapping_.resize(mapping_.size() - m);
    position_.resize(position_.size() - m);
  }
  return true;
}

bool CandidateSet::HasTriangle(int a, int b, int c, int pa, int pb, int pc) const {
  for (int k = 0; k < size(); ++k) {
    const int* mp = mapping(k);
    if (mp[a] == pa && mp[b] == pb && mp[c] == pc) return true;
  }
  return false;
}

void CandidateSet::RemapPoints(const std::vector<int>& to_original) {
  for (int& k : mapping_)
    if (k >= 0) k = to_original[k];
}

bool CandidateSet::HasFull() const {
  for (const Candidate& c : candidates_)
    if (c.num_found == num_markers_) return true;
  return false;
}

namespace {

inline Eigen::Vector3d Point(const double* xyz, int i) { return Eigen::Vector3d(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]); }

void MarkUsed(PartWorkspace* ws, int n, int m) {
  if (static_cast<int>(ws->stamp.size()) < n) ws->stamp.assign(n, 0);
  if (++ws->current == 0) {
    std::fill(ws->stamp.begin(), ws->stamp.end(), 0);
    ws->current = 1;
  }
  for (int k = 0; k < m; ++k)
    if (ws->mapping[k] >= 0) ws->stamp[ws->mapping[k]] = ws->current;
}

// The frame's points as float columns, once per point set and frame (see PartWorkspace::epoch).
// The columns are padded to a multiple of 4 with far-away points (the SIMD scan reads whole
// lanes; a padding point is never within any radius).
void LoadPoints(PartWorkspace* ws, const double* xyz, int n) {
  if (ws->loaded_xyz == xyz && ws->loaded_n == n && ws->loaded_epoch == ws->epoch && ws->epoch != 0) return;
  ws->loaded_xyz = xyz;
  ws->loaded_n = n;
  ws->loaded_epoch = ws->epoch;
  const int padded = (n + 3) & ~3;
  constexpr float kFar = 1e18f;
  ws->sx.assign(padded, kFar);
  ws->sy.assign(padded, kFar);
  ws->sz.assign(padded, kFar);
  ws->d2.resize(padded);
  for (int i = 0; i < n; ++i) {
    ws->sx[i] = static_cast<float>(xyz[3 * i]);
    ws->sy[i] = static_cast<float>(xyz[3 * i + 1]);
    ws->sz[i] = static_cast<float>(xyz[3 * i + 2]);
  }
  if (static_cast<int>(ws->stamp.size()) < padded) ws->stamp.resize(padded, 0);
}

// Nearest point to `pred` not stamped as used, within radius; -1 if none (of equally near
// points, the last). One pass computes the squared distances with used points set to infinity
// and their minimum; a second finds the index.
int Nearest(int n, const Eigen::Vector3d& pred, double radius, PartWorkspace& ws) {
  const float px = static_cast<float>(pred(0)), py = static_cast<float>(pred(1)), pz = static_cast<float>(pred(2));
  const float r2 = static_cast<float>(radius * radius);
  const float* __restrict x = ws.sx.data();
  const float* __restrict y = ws.sy.data();
  const float* __restrict z = ws.sz.data();
  float* __restrict d2 = ws.d2.data();
  const uint32_t* __restrict stamp = ws.stamp.data();
  float best = r2;
#if defined(__SSE4_1__)
  const int padded = (n + 3) & ~3;
  const __m128 vx = _mm_set1_ps(px), vy = _mm_set1_ps(py), vz = _mm_set1_ps(pz);
  const __m128 inf = _mm_set1_ps(std::numeric_limits<float>::infinity());
  const __m128i cur = _mm_set1_epi32(static_cast<int>(ws.current));
  __m128 vbest = _mm_set1_ps(r2);
  for (int i = 0; i < padded; i += 4) {
    const __m128 dx = _mm_sub_ps(_mm_loadu_ps(x + i), vx);
    const __m128 dy = _mm_sub_ps(_mm_loadu_ps(y + i), vy);
    const __m128 dz = _mm_sub_ps(_mm_loadu_ps(z + i), vz);
    __m128 d = _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
    const __m128 used = _mm_castsi128_ps(_mm_cmpeq_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(stamp + i)), cur));
    d = _mm_blendv_ps(d, inf, used);
    _mm_storeu_ps(d2 + i, d);
    vbest = _mm_min_ps(vbest, d);
  }
  vbest = _mm_min_ps(vbest, _mm_shuffle_ps(vbest, vbest, _MM_SHUFFLE(1, 0, 3, 2)));
  vbest = _mm_min_ps(vbest, _mm_shuffle_ps(vbest, vbest, _MM_SHUFFLE(2, 3, 0, 1)));
  best = _mm_cvtss_f32(vbest);
#else
  for (int i = 0; i < n; ++i) {
    const float dx = x[i] - px, dy = y[i] - py, dz = z[i] - pz;
    const float d = stamp[i] == ws.current ? std::numeric_limits<float>::infinity() : dx * dx + dy * dy + dz * dz;
    d2[i] = d;
    best = std::min(best, d);
  }
#endif
  for (int i = n - 1; i >= 0; --i)
    if (d2[i] == best) return i;  // best <= r2 by construction; no equal entry: none within
  return -1;
}

// Least-squares refinement of ws->mapping into a candidate (see header). Returns true if added.
bool Finish(const CompiledPart& part, const double* xyz, int n, const PartSearchOptions& options, PartWorkspace* ws,
            CandidateSet* out) {
  const int m = part.num_markers;
  const double tol = part.tolerance;
  if (static_cast<int>(part.vertex_tolerance.size()) != m) return false;
  ws->part_pts.resize(m);
  ws->world_pts.resize(m);
  ws->position.resize(m);
  RigidTransform pose;
  double rms = 0;
  int found = 0;
  bool done = false;
  ws->dropped.assign(m, 0);  // a vertex dropped as an outlier is not taken again (no add/drop cycles)
  for (int iter = 0; iter < 2 * m + 2 && !done; ++iter) {
    found = 0;
    for (int k = 0; k < m; ++k)
      if (ws->mapping[k] >= 0) {
        ws->part_pts[found] = part.local[k];
        ws->world_pts[found] = Point(xyz, ws->mapping[k]);
        ++found;
      }
    if (found < options.min_found || found < 3) return false;
    rms = FitRigid(ws->part_pts.data(), ws->world_pts.data(), found, &pose);
    // Drop the worst vertex outside tolerance, if any.
    int worst = -1;
    double worst_d = 1.0;  // deviation / vertex tolerance
    for (int k = 0; k < m; ++k)
      if (ws->mapping[k] >= 0) {
        const double d = (pose * part.local[k] - Point(xyz, ws->mapping[k])).norm() / part.vertex_tolerance[k];
        if (d > worst_d) {
          worst_d = d;
          worst = k;
        }
      }
    if (worst >= 0) {
      ws->mapping[worst] = -1;
      ws->dropped[worst] = 1;
      continue;
    }
    // Look for missing vertices at their fitted positions.
    bool added = false;
    if (found < m) {
      MarkUsed(ws, n, m);
      for (int k = 0; k < m; ++k)
        if (ws->mapping[k] < 0 && !ws->dropped[k]) {
          const int i = Nearest(n, pose * part.local[k], part.vertex_tolerance[k], *ws);
          if (i >= 0) {
            ws->mapping[k] = i;
            ws->stamp[i] = ws->current;
            added = true;
          }
        }
    }
    done = !added;
  }
  if (!done) return false;
  Candidate cand;
  cand.num_found = found;
  cand.rms_mm = rms;
  cand.score = found * kSupportWeight - rms / tol;
  cand.world_from_part = pose;
  for (int k = 0; k < m; ++k) ws->position[k] = ws->mapping[k] >= 0 ? Point(xyz, ws->mapping[k]) : pose * part.local[k];
  return out->Add(cand, ws->mapping.data(), ws->position.data(), options.max_candidates);
}

// Step 3 from a matched triangle (i -> a, j -> b, k -> c).
void Confirm(const CompiledPart& part, const TriangleSpec& t, int i, int j, int k, const double* xyz, int n,
             const PartSearchOptions& options, PartWorkspace* ws, CandidateSet* out) {
  const int m = part.num_markers;
  ws->mapping.assign(m, -1);
  ws->mapping[t.a] = i;
  ws->mapping[t.b] = j;
  ws->mapping[t.c] = k;
  MarkUsed(ws, n, m);
  const Eigen::Vector3d A = Point(xyz, i), B = Point(xyz, j), C = Point(xyz, k);
  const double radius = options.confirm_factor * part.tolerance;
  for (int v = 0; v < m; ++v) {
    if (v == t.a || v == t.b || v == t.c) continue;
    const int x = Nearest(n, FromTriangle(A, B, C, t.stu[v]), radius, *ws);  // eq. 1
    if (x >= 0) {
      ws->mapping[v] = x;
      ws->stamp[x] = ws->current;
    }
  }
  Finish(part, xyz, n, options, ws, out);
}

}  // namespace

void SearchPart(const CompiledPart& part, const double* xyz, int n, const DistanceTable& table,
                const PartSearchOptions& options, PartWorkspace* ws, CandidateSet* out) {
  out->Reset(part.num_markers);
  LoadPoints(ws, xyz, n);
  // Whole words, so that the scan below reads 8 flags at a time; the tail stays 0.
  const int words = (n + 7) / 8;
  if (static_cast<int>(ws->match.size()) < 8 * words) ws->match.resize(8 * words);
  std::fill(ws->match.begin() + n, ws->match.begin() + 8 * words, uint8_t{0});
  for (const TriangleSpec& t : part.triangles) {
    if (!options.all_triangles && !part.has_lookalike && out->HasFull()) break;
    ++out->triangles_searched;
    const float lo = t.d_ab - t.t_ab, hi = t.d_ab + t.t_ab;
    const auto [first, last] = table.Range(lo, hi);
    for (int x = first; x < last; ++x) {
      const DistanceTable::Pair pr = table.pair(x);
      if (pr.d < lo || pr.d > hi) continue;  // end buckets
      for (int orient = 0; orient < 2; ++orient) {
        const int i = orient ? pr.j : pr.i;
        const int j = orient ? pr.i : pr.j;
        const float* __restrict ri = table.Row(i);
        const float* __restrict rj = table.Row(j);
        // Branch-free pass (vectorised), then the few matches.
        uint8_t* __restrict match = ws->match.data();
        for (int k = 0; k < n; ++k)
          match[k] = static_cast<uint8_t>((std::abs(ri[k] - t.d_ac) <= t.t_ac) & (std::abs(rj[k] - t.d_bc) <= t.t_bc));
        // Most pairs match no third point (and a loose part's tolerances let many pairs
        // through): skip 8 flags per word, then visit the set bytes.
        for (int w = 0; w < words; ++w) {
          uint64_t bits;
          std::memcpy(&bits, match + 8 * w, sizeof bits);
          while (bits) {
            const int k = 8 * w + __builtin_ctzll(bits) / 8;
            bits &= bits - 1;  // each flag is 0 or 1: its byte holds one set bit
            if (k == i || k == j) continue;
            ++out->triangle_hits;
            if (out->HasTriangle(t.a, t.b, t.c, i, j, k)) continue;
            Confirm(part, t, i, j, k, xyz, n, options, ws, out);
          }
        }
      }
    }
  }
}

void SearchPartReference(const CompiledPart& part, const double* xyz, int n, const DistanceTable& table,
                         const PartSearchOptions& options, PartWorkspace* ws, CandidateSet* out) {
  out->Reset(part.num_markers);
  LoadPoints(ws, xyz, n);
  const std::vector<DistanceTable::Pair>& pairs = table.unsorted_pairs();
  for (const TriangleSpec& t : part.triangles) {
    if (!options.all_triangles && !part.has_lookalike && out->HasFull()) break;
    ++out->triangles_searched;
    // Linear scan of the table for edge a-b.
    for (const DistanceTable::Pair& pr : pairs) {
      if (std::abs(pr.d - t.d_ab) > t.t_ab) continue;
      for (int orient = 0; orient < 2; ++orient) {
        const int i = orient ? pr.j : pr.i;
        const int j = orient ? pr.i : pr.j;
        // Linear scan for edge a-c at i, then edge b-c read from the table.
        for (const DistanceTable::Pair& q : pairs) {
          if (q.i != i && q.j != i) continue;
          if (std::abs(q.d - t.d_ac) > t.t_ac) continue;
          const int k = q.i == i ? q.j : q.i;
          if (k == j || std::abs(table.Distance(j, k) - t.d_bc) > t.t_bc) continue;
          ++out->triangle_hits;
          if (out->HasTriangle(t.a, t.b, t.c, i, j, k)) continue;
          Confirm(part, t, i, j, k, xyz, n, options, ws, out);
        }
      }
    }
  }
}

bool TrackPart(const CompiledPart& part, const RigidTransform& prior, double radius_mm, const double* xyz, int n,
               const PartSearchOptions& options, PartWorkspace* ws, CandidateSet* out) {
  const int m = part.num_markers;
  LoadPoints(ws, xyz, n);
  ws->mapping.assign(m, -1);
  MarkUsed(ws, n, m);
  for (int v = 0; v < m; ++v) {
    const int x = Nearest(n, prior * part.local[v], std::max<double>(radius_mm, part.vertex_tolerance[v]), *ws);
    if (x >= 0) {
      ws->mapping[v] = x;
      ws->stamp[x] = ws->current;
    }
  }
  return Finish(part, xyz, n, options, ws, out);
}

}  // namespace ptm::label
