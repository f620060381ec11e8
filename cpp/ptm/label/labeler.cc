#include "ptm/label/labeler.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <tuple>

#include "ptm/label/adapt.h"
#include "ptm/label/distance_table.h"
#include "ptm/label/labeler_workspace.h"
#include "ptm/label/pose_prior.h"
#include "ptm/label/thread_pool.h"

namespace ptm::label {

bool LabelerOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (max_triangles < 0) return fail("max_triangles must be >= 0, got " + std::to_string(max_triangles));
  if (max_candidates < 1) return fail("max_candidates must be >= 1, got " + std::to_string(max_candidates));
  if (min_found < 3) return fail("min_found must be >= 3, got " + std::to_string(min_found));
  if (!(track_radius_mm > 0.0)) return fail("track_radius_mm must be > 0, got " + std::to_string(track_radius_mm));
  if (!(confirm_factor >= 1.0)) return fail("confirm_factor must be >= 1, got " + std::to_string(confirm_factor));
  if (max_nodes < 0) return fail("max_nodes must be >= 0, got " + std::to_string(max_nodes));
  if (prior_chunk < 1) return fail("prior_chunk must be >= 1, got " + std::to_string(prior_chunk));
  if (extra_min_bands < 1) return fail("extra_min_bands must be >= 1, got " + std::to_string(extra_min_bands));
  if (!(widen_factor >= 1.0 && widen_factor <= 10.0))
    return fail("widen_factor must be in [1, 10], got " + std::to_string(widen_factor));
  if (!(track_tolerance_factor >= 1.0))
    return fail("track_tolerance_factor must be >= 1, got " + std::to_string(track_tolerance_factor));
  if (track_coast_frames < 0)
    return fail("track_coast_frames must be >= 0, got " + std::to_string(track_coast_frames));
  if (!(isolated_max_rms_mm > 0.0))
    return fail("isolated_max_rms_mm must be > 0, got " + std::to_string(isolated_max_rms_mm));
  if (!(isolated_supported_max_rms_mm > 0.0))
    return fail("isolated_supported_max_rms_mm must be > 0, got " + std::to_string(isolated_supported_max_rms_mm));
  if (continuity_coast_frames < 0)
    return fail("continuity_coast_frames must be >= 0, got " + std::to_string(continuity_coast_frames));
  if (!(pose_prior_weight >= 0.0 && pose_prior_weight <= 10.0))
    return fail("pose_prior_weight must be in [0, 10], got " + std::to_string(pose_prior_weight));
  {
    AdaptOptions adapt;
    adapt.adapt_frames = adapt_frames;
    adapt.max_part_factor = adapt_part_factor;
    std::string adapt_why;
    if (!adapt.IsValid(&adapt_why)) return fail(adapt_why);
  }
  if (bidirectional && !use_prior)
    return fail("bidirectional needs use_prior (both passes run with the temporal prior)");
  if (!(parallel_min_us >= 0.0)) return fail("parallel_min_us must be >= 0, got " + std::to_string(parallel_min_us));
  if (!(pool_spin_us >= 0.0 && pool_spin_us <= 1e6))
    return fail("pool_spin_us must be in [0, 1e6], got " + std::to_string(pool_spin_us));
  if (!(isolated_max_rms > 0.0))
    return fail("isolated_max_rms must be > 0, got " + std::to_string(isolated_max_rms));
  if (isolated_min_found < 3)
    return fail("isolated_min_found must be >= 3, got " + std::to_string(isolated_min_found));
  return true;
}

void LabelerOptions::Check() const {
  std::string why;
  if (!IsValid(&why)) throw std::invalid_argument("invalid labeler options: " + why);
}



Labeler::Labeler(BodyModel model, LabelerOptions options) : model_(std::move(model)), options_(options) {
  options_.Check();
  body_ = CompileBody(model_, options_.max_triangles);
  // Tracking re-confirms a part near its predicted pose, where a chance match is unlikely: its
  // tolerances may be looser than the search's (skin motion beyond what the fit saw).
  tracked_parts_ = body_.parts;
  for (CompiledPart& part : tracked_parts_) {
    part.tolerance *= static_cast<float>(options_.track_tolerance_factor);
    for (float& t : part.vertex_tolerance) t *= static_cast<float>(options_.track_tolerance_factor);
  }
  widened_parts_ = body_.parts;
  const float widen = static_cast<float>(options_.widen_factor);
  for (CompiledPart& part : widened_parts_) {
    part.tolerance *= widen;
    for (float& t : part.vertex_tolerance) t *= widen;
    for (TriangleSpec& tri : part.triangles) {
      tri.t_ab *= widen;
      tri.t_ac *= widen;
      tri.t_bc *= widen;
    }
  }
  // A vertex within this distance of where the prior puts it is that vertex: no more than half
  // the part's smallest marker spacing, so one mapping of the part at most agrees with the prior.
  for (const CompiledPart& part : body_.parts) {
    double spacing = std::numeric_limits<double>::infinity();
    for (int a = 0; a < part.num_markers; ++a)
      for (int b = a + 1; b < part.num_markers; ++b) spacing = std::min(spacing, (part.local[a] - part.local[b]).norm());
    continuity_gate_mm_.push_back(std::min(options_.track_radius_mm, 0.5 * spacing));
  }
  if (options_.adapt_frames > 0.0) {
    fit_body_ = body_;
    AdaptOptions adapt;
    adapt.adapt_frames = options_.adapt_frames;
    adapt.max_part_factor = options_.adapt_part_factor;
    adapter_ = std::make_unique<ToleranceAdapter>(fit_body_, adapt);
  }
  pool_ = std::make_unique<ThreadPool>(options_.num_threads, options_.pool_spin_us);
  const int nt = pool_->num_threads();
  for (int w = 0; w < nt; ++w) {
    auto ws = std::make_unique<Workspace>();
    ws->sets.resize(model_.num_parts());
    ws->part_ws.resize(w == 0 ? nt : 1);
    workspaces_.push_back(std::move(ws));
  }
}

Labeler::~Labeler() = default;

LabelResult Labeler::Label(const double* xyz, int n, const LabelResult* prior) {
  const bool can = pool_->num_threads() > 1;
  const bool adaptive = can && options_.parallel_min_us > 0.0;
  // Adaptive: only heavy frames (parallel_now_), and only while the workers still spin from the
  // last one (frames back to back). A frame that comes later finds them asleep, and on 2 cores
  // a woken pool made even 330 us frames slower (docs/labeling.md, threads).
  bool warm = false;
  if (adaptive && has_last_end_)
    warm = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - last_end_).count() <
           options_.pool_spin_us;
  const bool parallel = can && (!adaptive || (parallel_now_ && warm));
  if (adapter_) AdaptTolerances(prior);
  workspaces_[0]->batch = false;
  LabelResult r = LabelFrame(xyz, n, prior, workspaces_[0].get(), parallel);
  if (adapter_) adapter_->Update(xyz, n, r);
  if (adaptive) {
    frame_us_avg_ = frame_us_avg_ < 0.0 ? r.time_us : 0.8 * frame_us_avg_ + 0.2 * r.time_us;
    // Hysteresis: a parallel frame is faster than its serial time, so leave the pool only well
    // below the threshold.
    parallel_now_ = frame_us_avg_ >= (parallel ? 0.6 : 1.0) * options_.parallel_min_us;
    last_end_ = std::chrono::steady_clock::now();
    has_last_end_ = true;
  }
  return r;
}

std::vector<LabelResult> Labeler::LabelBatch(const double* xyz, int num_frames, int n) {
  std::vector<LabelResult> out(std::max(0, num_frames));
  if (num_frames <= 0) return out;
  const size_t stride = static_cast<size_t>(n) * 3;
  for (auto& ws : workspaces_) ws->batch = true;
  if (!options_.use_prior) {
    pool_->ParallelFor(num_frames, [&](int f, int worker) {
      out[f] = LabelFrame(xyz + stride * f, n, nullptr, workspaces_[worker].get(), false);
    });
  } else {
    const int chunk = options_.prior_chunk;
    const int num_chunks = (num_frames + chunk - 1) / chunk;
    // Adapting: each chunk is a stream of its own on its worker's single-threaded Labeler.
    if (adapter_) {
      LabelerOptions one = options_;
      one.num_threads = 1;
      one.max_nodes = WorkBudget(options_, true);
      while (static_cast<int>(stream_labelers_.size()) < pool_->num_threads())
        stream_labelers_.push_back(std::make_unique<Labeler>(model_, one));
    }
    pool_->ParallelFor(num_chunks, [&](int c, int worker) {
      const int begin = c * chunk, end = std::min(num_frames, begin + chunk);
      Workspace* ws = workspaces_[worker].get();
      auto frame = [&](int f, const LabelResult* prior) {
        return adapter_ ? stream_labelers_[worker]->Label(xyz + stride * f, n, prior)
                        : LabelFrame(xyz + stride * f, n, prior, ws, false);
      };
      for (int f = begin; f < end; ++f) out[f] = frame(f, f > begin ? &out[f - 1] : nullptr);
      if (!options_.bidirectional) return;
      std::vector<LabelResult> back(end - begin);
      for (int f = end - 1; f >= begin; --f) back[f - begin] = frame(f, f < end - 1 ? &back[f - begin + 1] : nullptr);
      for (int f = begin; f < end; ++f) out[f] = MergeDirections(out[f], back[f - begin], model_.num_markers());
    });
  }
  return out;
}

void Labeler::AdaptTolerances(const LabelResult* prior) {
  if (prior == nullptr) adapter_->Reset();
  if (!adapter_->changed()) return;
  adapter_->Apply(&body_);
  for (size_t p = 0; p < body_.parts.size(); ++p) {
    ScalePartTolerances(body_.parts[p], options_.track_tolerance_factor, &tracked_parts_[p]);
    ScalePartTolerances(body_.parts[p], options_.widen_factor, &widened_parts_[p]);
  }
}

std::vector<std::vector<Labeler::CandidateInfo>> Labeler::LastCandidates() const {
  const Workspace& ws = *workspaces_[0];
  std::vector<std::vector<CandidateInfo>> out(ws.sets.size());
  for (size_t p = 0; p < ws.sets.size(); ++p) {
    const CandidateSet& set = ws.sets[p];
    for (int c = 0; c < set.size(); ++c) {
      CandidateInfo info;
      info.num_found = set[c].num_found;
      info.rms_mm = set[c].rms_mm;
      info.score = set[c].score;
      for (int v = 0; v < set.num_markers(); ++v) {
        const int k = set.mapping(c)[v];
        info.rows.push_back(k >= 0 && k < static_cast<int>(ws.rows.size()) ? ws.rows[k] : -1);
      }
      out[p].push_back(std::move(info));
    }
  }
  return out;
}

LabelResult Labeler::LabelFrame(const double* xyz, int n, const LabelResult* prior, Workspace* ws,
                                bool parallel_parts) {
  const auto t0 = std::chrono::steady_clock::now();
  if (n < 0) throw std::invalid_argument("Label: negative point count " + std::to_string(n));
  if (ws->retry_depth == 0) ws->nodes_left = WorkBudget(options_, ws->batch);
  const int np = model_.num_parts();
  // Compact the finite rows.
  ws->pts.resize(static_cast<size_t>(n) * 3);
  ws->rows.clear();
  int m = 0;
  for (int r = 0; r < n; ++r) {
    const double* p = xyz + 3 * r;
    if (!(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]))) continue;
    ws->pts[3 * m] = p[0];
    ws->pts[3 * m + 1] = p[1];
    ws->pts[3 * m + 2] = p[2];
    ws->rows.push_back(r);
    ++m;
  }
  if (m > 65535) throw std::invalid_argument("Label: too many points (" + std::to_string(m) + " > 65535)");
  // New points in the (reused) buffers: the part workspaces reload their float columns.
  for (PartWorkspace& pw : ws->part_ws) pw.epoch = ++epoch_;
  const double* pts = ws->pts.data();

  PartSearchOptions pso;
  pso.max_candidates = options_.max_candidates;
  pso.min_found = options_.min_found;
  pso.confirm_factor = options_.confirm_factor;
  pso.all_triangles = options_.all_triangles;

  // Temporal prior: prune a part to its re-confirmed tracked candidate.
  PartSearchOptions track = pso;
  track.confirm_factor = 1.0;
  ws->pruned.assign(np, 0);
  ws->widened.assign(np, 0);
  ws->widened_sets.resize(np);
  ws->pso = pso;
  int num_pruned = 0;
  if (prior != nullptr && static_cast<int>(prior->parts.size()) == np) {
    for (int p = 0; p < np; ++p) {
      CandidateSet& set = ws->sets[p];
      set.Reset(body_.parts[p].num_markers);
      // Trackable (UpdateTracks): not an ambiguous part (its pose may be the turned-round one),
      // nor a lone triangle; or a track coasting through a few lost frames.
      const PartResult& pp = prior->parts[p];
      if (!pp.trackable) continue;
      const int need = std::max(3, body_.parts[p].num_markers - 1);
      if (TrackPart(tracked_parts_[p], pp.predicted, options_.track_radius_mm, pts, m, track, &ws->part_ws[0], &set) &&
          set[0].num_found >= need) {
        ws->pruned[p] = 1;
        ++num_pruned;
      } else {
        set.Reset(body_.parts[p].num_markers);
      }
    }
  }
  if (num_pruned < np) {
    // With tracked parts, the other parts are searched among the points the tracked candidates
    // did not take (points of shared markers stay available); indices are mapped back below.
    const double* spts = pts;
    int sm = m;
    ws->sub_rows.clear();
    if (num_pruned > 0) {
      ws->claimed.assign(m, 0);
      for (int p = 0; p < np; ++p) {
        if (!ws->pruned[p]) continue;
        const int* map = ws->sets[p].mapping(0);
        for (int v = 0; v < body_.parts[p].num_markers; ++v)
          if (map[v] >= 0 && !body_.shared_marker[body_.part_markers[p][v]]) ws->claimed[map[v]] = 1;
      }
      ws->sub_pts.clear();
      for (int k = 0; k < m; ++k)
        if (!ws->claimed[k]) {
          ws->sub_rows.push_back(k);
          ws->sub_pts.insert(ws->sub_pts.end(), {pts[3 * k], pts[3 * k + 1], pts[3 * k + 2]});
        }
      spts = ws->sub_pts.data();
      sm = static_cast<int>(ws->sub_rows.size());
    }
    ws->table.Build(spts, sm);
    // The reference method searches every part on its own, as the paper does.
    const bool share = options_.share_searches && options_.method == Method::kFast;
    auto search = [&](int p, int worker) {
      if (ws->pruned[p]) return;
      if (share && body_.search_class[p] >= 0 && !ws->pruned[body_.search_class[p]]) return;
      if (options_.method == Method::kFast)
        SearchPart(body_.parts[p], spts, sm, ws->table, pso, &ws->part_ws[worker], &ws->sets[p]);
      else
        SearchPartReference(body_.parts[p], spts, sm, ws->table, pso, &ws->part_ws[worker], &ws->sets[p]);
      if (!ws->sub_rows.empty()) ws->sets[p].RemapPoints(ws->sub_rows);
    };
    if (parallel_parts)
      pool_->ParallelFor(np, search);
    else
      for (int p = 0; p < np; ++p) search(p, 0);
    // Parts identical to an earlier one share its (identical) search result.
    if (share)
      for (int p = 0; p < np; ++p) {
        const int q = body_.search_class[p];
        if (q >= 0 && !ws->pruned[p] && !ws->pruned[q]) ws->sets[p] = ws->sets[q];
      }
  }
  if (options_.pose_prior_weight > 0)
    AddPosePriors(model_, options_.pose_prior_weight, options_.max_candidates, &ws->sets);

  LabelResult result;
  const bool ok = SolveAndFill(ws, pts, m, prior, &result, parallel_parts);
  if (num_pruned > 0 && !ok) {
    // Some tracked parts did not survive the whole-body check (their tracked candidate clashes
    // with the rest): label the frame again without them as prior; the parts that did survive
    // keep theirs. Each retry drops at least one part, so this ends, at worst with no prior.
    LabelResult reduced;
    reduced.parts = prior->parts;
    for (int p = 0; p < np; ++p)
      if (ws->rejected[p]) reduced.parts[p].trackable = false;  // rejected: tracked, not chosen
    ++ws->retry_depth;
    LabelResult fresh = LabelFrame(xyz, n, &reduced, ws, parallel_parts);
    --ws->retry_depth;
    UpdateTracks(prior, &fresh);
    if (options_.method == Method::kFast) fresh.nodes = WorkBudget(options_, ws->batch) - ws->nodes_left;
    return fresh;
  }
  result.used_prior = num_pruned > 0;
  result.parallel_parts = parallel_parts && num_pruned < np;
  if (options_.method == Method::kFast) result.nodes = WorkBudget(options_, ws->batch) - ws->nodes_left;
  for (int p = 0; p < np; ++p) result.parts[p].tracked = ws->pruned[p] && result.parts[p].found;
  UpdateTracks(prior, &result);
  // Map compact indices back to input rows.
  std::vector<int> assignment(n, -1);
  for (int k = 0; k < m; ++k) assignment[ws->rows[k]] = result.assignment[k];
  result.assignment = std::move(assignment);
  result.time_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace ptm::label
