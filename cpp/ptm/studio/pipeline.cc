#include "ptm/studio/pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "ptm/label/thread_pool.h"

namespace ptm::studio {

namespace {
int64_t ThreadCpuNs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
void BusyWaitUs(int64_t us) {
  const int64_t until = NowNs() + us * 1000;
  while (NowNs() < until) {
  }
}
constexpr size_t kEncoderHistory = 4096;  // samples kept per camera (~4 s at 1 kHz)
constexpr int64_t kWaitMarginNs = 500'000;  // added to a head's largest recent lag
constexpr int64_t kWaitPollNs = 100'000;    // the wait's drain period

// A solved skeleton frame as the frame's record carries it (matrices row-major).
void FillSegments(const skeleton::SkeletonFrame& in, std::vector<SegmentRecord>* out) {
  out->resize(in.bones.size());
  for (size_t b = 0; b < in.bones.size(); ++b) {
    const skeleton::BoneState& s = in.bones[b];
    SegmentRecord& r = (*out)[b];
    r.valid = s.valid;
    r.estimated = s.estimated;
    for (int i = 0; i < 3; ++i) {
      for (int k = 0; k < 3; ++k) r.world_from_segment[3 * i + k] = s.world_from_segment(i, k);
      r.joint_mm[i] = s.joint_in_world[i];
      r.angles_rad[i] = s.angles_rad[i];
    }
  }
}

Eigen::Matrix3d RowMajor(const std::array<double, 9>& m) {
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) r(i, k) = m[3 * i + k];
  return r;
}

double RotationAngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double c = std::clamp(((a.transpose() * b).trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}
}  // namespace

int64_t HeadWait::BoundNs(int64_t cap_ns) const {
  if (count_ == 0) return cap_ns;
  int64_t worst = 0;
  for (int i = 0; i < count_; ++i) worst = std::max(worst, lags_[i]);
  return std::min(cap_ns, worst + kWaitMarginNs);
}

void HeadWait::Observe(int64_t lag_ns) {
  lags_[next_] = std::max<int64_t>(0, lag_ns);
  next_ = (next_ + 1) % kWindow;
  count_ = std::min(count_ + 1, kWindow);
}

Studio::Studio(FrameSource* source, HeadSystem* heads, std::vector<Camera> cameras,
               label::BodyModel model, std::vector<int> truth_to_model, StudioOptions options)
    : source_(source),
      heads_(heads),
      cameras_(std::move(cameras)),
      model_(std::move(model)),
      truth_to_model_(std::move(truth_to_model)),
      options_(std::move(options)),
      input_(static_cast<size_t>(std::max(1, options_.queue_depth))),
      output_(4096) {
  if (source_->num_cameras() != static_cast<int>(cameras_.size()))
    throw std::invalid_argument("studio: the source has " + std::to_string(source_->num_cameras()) +
                                " cameras but the configuration " + std::to_string(cameras_.size()));
  extract_pool_ = std::make_unique<label::ThreadPool>(std::max(1, options_.extract_threads));
  for (size_t c = 0; c < cameras_.size(); ++c) extractors_.emplace_back(options_.extract);
  blobs_.resize(cameras_.size());
  reconstructor_ = std::make_unique<Reconstructor>(cameras_, options_.reconstruct);
  model_.Check();
  labeler_ = std::make_unique<label::Labeler>(model_, options_.label);
  if (options_.skeleton) {
    const skeleton::Skeleton& sk = *options_.skeleton;
    if (sk.num_parts != static_cast<int>(model_.parts.size()) || sk.num_bones() == 0)
      throw std::invalid_argument("studio: the skeleton has " + std::to_string(sk.num_bones()) + " bones over " +
                                  std::to_string(sk.num_parts) + " parts but the body model has " +
                                  std::to_string(model_.parts.size()) + " parts");
    skeleton_solver_ = std::make_unique<skeleton::SkeletonSolver>(sk);
    truth_solver_ = std::make_unique<skeleton::SkeletonSolver>(sk);
    // The simulated marker standing for each part marker (accuracy against the truth).
    truth_of_part_marker_.resize(model_.parts.size());
    for (size_t p = 0; p < model_.parts.size(); ++p)
      for (int mk : model_.parts[p].markers) {
        int j = -1;
        for (size_t i = 0; i < truth_to_model_.size() && j < 0; ++i)
          if (truth_to_model_[i] == mk) j = static_cast<int>(i);
        truth_of_part_marker_[p].push_back(j);
      }
    skeleton_accuracy_.observed.resize(sk.bones.size());
    skeleton_accuracy_.estimated.resize(sk.bones.size());
  }
  encoder_.resize(cameras_.size());
  last_angles_.assign(cameras_.size(), Eigen::Vector2d(NAN, NAN));
  head_wait_.resize(cameras_.size());
  missed_.assign(cameras_.size(), 0);
  missed_newest_ns_.assign(cameras_.size(), INT64_MIN);
  head_counters_.resize(cameras_.size());
  if (options_.lockstep_frames < 0)
    throw std::invalid_argument("studio: lockstep_frames must be >= 0");
  if (options_.every_frame && options_.lockstep_frames > 1)
    throw std::invalid_argument("studio: with every_frame, lockstep_frames must be 0 or 1");
}

Studio::~Studio() {
  RequestStop();
  Wait();
}

bool Studio::Start(std::string* why) {
  if (!options_.take_path.empty()) {
    TakeHeader h;
    h.frame_rate_hz = source_->frame_rate_hz();
    for (const auto& c : cameras_) h.camera_ids.push_back(c.id());
    h.marker_names = model_.marker_names;
    for (const auto& p : model_.parts) h.part_names.push_back(p.name);
    h.metadata_json = options_.take_metadata_json;
    if (!writer_.Open(options_.take_path, h, options_.flush_every_frames, why)) return false;
  }
  running_ = true;
  start_ns_ = window_start_ns_ = NowNs();
  output_thread_ = std::thread([this] { OutputLoop(); });
  process_thread_ = std::thread([this] { ProcessLoop(); });
  source_thread_ = std::thread([this] { SourceLoop(); });
  return true;
}

void Studio::RequestStop() {
  {
    std::lock_guard<std::mutex> lock(gate_mu_);
    stop_requested_ = true;
  }
  gate_cv_.notify_all();
  source_->RequestStop();
}

void Studio::Wait() {
  if (source_thread_.joinable()) source_thread_.join();
  if (process_thread_.joinable()) process_thread_.join();
  if (output_thread_.joinable()) output_thread_.join();
  running_ = false;
}

void Studio::Error(const std::string& e) {
  std::lock_guard<std::mutex> lock(stats_mu_);
  if (errors_.size() < 100) errors_.push_back(e);
}

std::vector<std::string> Studio::errors() const {
  std::lock_guard<std::mutex> lock(stats_mu_);
  return errors_;
}

void Studio::SourceLoop() {
  const bool lockstep = options_.lockstep_frames > 0;
  for (;;) {
    if (lockstep) {
      std::unique_lock<std::mutex> lock(gate_mu_);
      gate_cv_.wait(lock, [&] { return delivered_ < granted_ || stop_requested_; });
      if (delivered_ >= granted_) break;  // stop requested
    }
    Work w;
    if (!source_->Next(&w.frame)) break;
    // The heads that latch read their latch for this frame now, while it waits and is extracted.
    if (options_.use_head_latch) {
      const double rate = source_->frame_rate_hz();
      heads_->RequestLatch(w.frame.frame_index, w.frame.timestamp_ns,
                           rate > 0 ? static_cast<int64_t>(1e9 / rate) : 0);
    }
    const int64_t t1 = NowNs();
    busy_source_ns_ = ThreadCpuNs();
    ++frames_in_;
    w.queued_ns = t1;
    if (options_.every_frame) {
      if (!input_.Push(std::move(w))) break;
    } else if (!input_.TryPush(w)) {
      ++dropped_input_;  // behind: drop at the input, keep latency low
    }
    if (lockstep) {
      {
        std::lock_guard<std::mutex> lock(gate_mu_);
        ++delivered_;
      }
      gate_cv_.notify_all();
    }
  }
  {
    std::lock_guard<std::mutex> lock(gate_mu_);
    source_done_ = true;
  }
  gate_cv_.notify_all();
  input_.Close();
}

void Studio::ProcessLoop() {
  Work w;
  while (input_.Pop(&w)) {
    Output out;
    Process(w, &out);
    busy_process_ns_ = ThreadCpuNs();
    output_.Push(std::move(out));
  }
  output_.Close();
}

void Studio::Process(Work& w, Output* out) {
  const SourceFrame& f = w.frame;
  const int num_cams = static_cast<int>(cameras_.size());
  const int64_t t_start = NowNs();
  // 1. Extraction, cameras in parallel (each camera's extractor is used by one task only).
  extract_pool_->ParallelFor(num_cams, [&](int c, int) {
    blobs_[c].clear();
    const CameraImage& im = f.images[c];
    if (!im.ok) return;
    ImageView view{im.data, im.width, im.height, im.stride};
    extractors_[c].Extract(view, &blobs_[c]);
  });
  const int64_t t_extract = NowNs();

  // 2. Head angles at the exposure time, from the encoder samples received so far.
  FrameRecord& rec = out->record;
  rec.frame_index = f.frame_index;
  rec.timestamp_ns = f.timestamp_ns;
  rec.cameras.resize(num_cams);
  FrameInput input;
  input.frame_index = f.frame_index;
  input.timestamp_ns = f.timestamp_ns;
  // The samples received so far; then one wait, for all heads at once, for a sample after the
  // exposure from each head that samples on its own clock (the Modbus poller), so its pose is
  // interpolated, not extrapolated, or for its latch read when it latches. Each head is waited
  // for up to its own recent bound; a head whose driver is not answering, or that missed its
  // last deadline and has not answered since, is not waited for (its pose is extrapolated if it
  // can be, unknown otherwise; a latching head's is unknown).
  std::vector<std::vector<EncoderSampleRecord>> fresh(num_cams);
  std::vector<HeadCounters> counted(num_cams);
  std::vector<char> latching(num_cams, 0), fallback(num_cams, 0);
  std::vector<LatchedPose> latched(num_cams, LatchedPose::kMissed);
  std::vector<Eigen::Vector2d> latched_angles(num_cams, Eigen::Vector2d(NAN, NAN));
  auto newest = [&](int c) {
    int64_t t = encoder_[c].empty() ? INT64_MIN : encoder_[c].back().timestamp_ns;
    for (const auto& e : fresh[c]) t = std::max(t, e.timestamp_ns);
    return t;
  };
  // Head c's pose for this frame is in: its latch read (ok, failed, or missed: then the pose is
  // taken from the polled samples received so far, not waited for, so that the frames the latch
  // misses cost no latency), or, for a head that does not latch, a polled sample after the
  // exposure.
  auto have = [&](int c) {
    if (latching[c]) {
      Eigen::Vector2d& q = latched_angles[c];
      latched[c] = heads_->Latched(c, f.frame_index, &q.x(), &q.y());
      if (latched[c] == LatchedPose::kPending) return false;
      if (latched[c] == LatchedPose::kMissed) {
        latching[c] = 0;
        fallback[c] = 1;
      }
      return true;
    }
    return newest(c) >= f.timestamp_ns;
  };
  const int64_t cap_ns = static_cast<int64_t>(options_.max_encoder_wait_ms * 1e6);
  std::vector<int64_t> deadline(num_cams, 0);
  std::vector<int> waiting;
  const int64_t wait_start = NowNs();
  for (int c = 0; c < num_cams; ++c) {
    if (c < static_cast<int>(f.encoder.size())) fresh[c] = f.encoder[c];
    heads_->DrainSamples(c, &fresh[c]);
    if (missed_[c] && newest(c) > missed_newest_ns_[c]) missed_[c] = 0;  // it answered again
    const bool own_clock = f.encoder.empty() || f.encoder[c].empty();
    latching[c] = own_clock && options_.use_head_latch && heads_->Latches(c);
    if (latching[c]) latched[c] = LatchedPose::kPending;
    if (!own_clock || !f.images[c].ok || have(c) || cap_ns <= 0) continue;
    if (!heads_->Responsive(c)) {
      ++counted[c].not_waited_unresponsive;
    } else if (missed_[c]) {
      ++counted[c].not_waited_missed;
    } else {
      ++counted[c].waits;
      deadline[c] = std::min(f.timestamp_ns + head_wait_[c].BoundNs(cap_ns), wait_start + cap_ns);
      waiting.push_back(c);
    }
  }
  while (!waiting.empty()) {
    const int64_t now = NowNs();
    for (size_t i = 0; i < waiting.size();) {
      const int c = waiting[i];
      heads_->DrainSamples(c, &fresh[c]);
      if (have(c)) {
        head_wait_[c].Observe(now - f.timestamp_ns);
      } else if (now >= deadline[c]) {
        ++counted[c].wait_timeouts;
        head_wait_[c].Observe(cap_ns);
        missed_[c] = 1;
        missed_newest_ns_[c] = newest(c);
      } else {
        ++i;
        continue;
      }
      waiting[i] = waiting.back();
      waiting.pop_back();
    }
    if (!waiting.empty()) heads_->WaitForLatch(kWaitPollNs);  // woken early by a latch read
  }
  for (int c = 0; c < num_cams; ++c) {
    CameraRecord& cr = rec.cameras[c];
    cr.camera = static_cast<uint16_t>(c);
    cr.encoder = fresh[c];
    auto& hist = encoder_[c];
    for (const auto& e : fresh[c]) {
      if (!hist.empty() && e.timestamp_ns <= hist.back().timestamp_ns) continue;
      hist.push_back({e.timestamp_ns, e.pan_rad, e.tilt_rad});
    }
    if (hist.size() > kEncoderHistory) hist.erase(hist.begin(), hist.end() - kEncoderHistory);
    // The few samples around the exposure time (binary search), interpolated by EncoderTrack.
    auto it = std::lower_bound(hist.begin(), hist.end(), f.timestamp_ns,
                               [](const EncoderSample& e, int64_t t) { return e.timestamp_ns < t; });
    const auto lo = it - std::min<std::ptrdiff_t>(2, it - hist.begin());
    const auto hi = it + std::min<std::ptrdiff_t>(2, hist.end() - it);
    HeadAngles a;
    try {
      a = EncoderTrack(std::vector<EncoderSample>(lo, hi)).At(f.timestamp_ns,
                                static_cast<int64_t>(options_.max_encoder_gap_ms * 1e6),
                                static_cast<int64_t>(options_.max_encoder_extrapolation_ms * 1e6));
    } catch (const std::exception&) {
      a.status = AngleStatus::kNotFinite;
    }
    bool from_latch = false;
    if (latching[c] && f.images[c].ok && cap_ns <= 0 && latched[c] == LatchedPose::kPending) {
      fallback[c] = 1;  // no waiting asked for: the polled samples' pose, extrapolated
    } else if (latching[c] && f.images[c].ok) {
      if (latched[c] == LatchedPose::kOk) {
        a.status = AngleStatus::kOk;
        a.pan_rad = latched_angles[c].x();
        a.tilt_rad = latched_angles[c].y();
        from_latch = true;
        ++counted[c].latched;
      } else {
        a.status = AngleStatus::kNotFinite;  // failed or not in time: only this head's frame
        ++counted[c].latch_lost;
      }
    }
    if (fallback[c] && f.images[c].ok) ++counted[c].latch_fallbacks;  // polled, as without a latch
    cr.pan_rad = a.ok() ? a.pan_rad : NAN;
    cr.tilt_rad = a.ok() ? a.tilt_rad : NAN;
    cr.latched = from_latch;
    if (a.ok()) last_angles_[c] = {a.pan_rad, a.tilt_rad};
    for (const Blob& b : blobs_[c]) cr.centroids.push_back({b.x, b.y, b.flags});
    const CameraImage& im = f.images[c];
    if (!im.ok) {
      cr.state = im.late ? CameraState::kLate : CameraState::kNoImage;
      ++(im.late ? late_cams_ : missing_cams_);
      ++(im.late ? counted[c].late : counted[c].no_image);
      continue;
    }
    if (!a.ok()) {
      cr.state = CameraState::kPoseUnknown;
      ++pose_unknown_cams_;
      ++counted[c].pose_unknown;
      continue;  // centroids recorded but not used while the angle is unknown
    }
    cr.state = CameraState::kUsed;
    const int64_t doubtful_ns = static_cast<int64_t>(options_.doubtful_encoder_gap_ms * 1e6);
    if (from_latch) {
      // Exact at the exposure: no interpolation to doubt.
    } else if (it == hist.end()) {
      // Held past the newest sample: as doubtful as the middle of a gap twice as wide.
      if (!hist.empty() && 2 * (f.timestamp_ns - hist.back().timestamp_ns) > doubtful_ns)
        ++counted[c].held_past_newest;
    } else if (it != hist.begin() && it->timestamp_ns != f.timestamp_ns &&
               it->timestamp_ns - (it - 1)->timestamp_ns > doubtful_ns) {
      ++counted[c].wide_gap;
    }
    CameraFrame cf;
    cf.camera = c;
    cf.pan_rad = a.pan_rad;
    cf.tilt_rad = a.tilt_rad;
    cf.centroids_px.resize(static_cast<Eigen::Index>(blobs_[c].size()), 2);
    cf.centroid_flags.resize(blobs_[c].size());
    for (size_t i = 0; i < blobs_[c].size(); ++i) {
      cf.centroids_px(static_cast<Eigen::Index>(i), 0) = blobs_[c][i].x;
      cf.centroids_px(static_cast<Eigen::Index>(i), 1) = blobs_[c][i].y;
      cf.centroid_flags[i] = blobs_[c][i].flags;
    }
    input.cameras.push_back(std::move(cf));
  }

  const int64_t t_angles = NowNs();

  // 3. Reconstruction.
  FrameResult recon;
  reconstructor_->Reconstruct(input, &recon);
  rec.flags = recon.flags;
  const int64_t t_recon = NowNs();

  // 4. Labeling (part searches on the labeler's pool), with the previous frame as a prior that
  //    is re-confirmed from this frame's points only.
  const int n = static_cast<int>(recon.points.size());
  std::vector<double> xyz(3 * static_cast<size_t>(n));
  std::vector<Eigen::Vector3d> pts(n);
  for (int i = 0; i < n; ++i) {
    pts[i] = recon.points[i].position_mm;
    for (int k = 0; k < 3; ++k) xyz[3 * i + k] = pts[i][k];
  }
  label::LabelResult lab = labeler_->Label(xyz.data(), n,
                                           options_.use_prior && have_prior_ ? &prior_ : nullptr);
  if (options_.slow_stage_us > 0) BusyWaitUs(options_.slow_stage_us);
  const int64_t t_label = NowNs();
  rec.points.resize(n);
  for (int i = 0; i < n; ++i) {
    const ReconstructedPoint& p = recon.points[i];
    PointRecord& pr = rec.points[i];
    pr.x_mm = p.position_mm.x();
    pr.y_mm = p.position_mm.y();
    pr.z_mm = p.position_mm.z();
    pr.rms_px = static_cast<float>(p.rms_residual_px);
    pr.rms_mm = static_cast<float>(p.rms_residual_mm);
    pr.quality = static_cast<float>(p.quality);
    pr.label = lab.assignment.empty() ? -1 : lab.assignment[i];
    pr.num_views = static_cast<uint16_t>(p.num_observations);
    pr.camera_mask = 0;
    for (int o = p.first_observation; o < p.first_observation + p.num_observations; ++o) {
      const int cam = recon.observations[static_cast<size_t>(o)].camera;
      if (cam >= 0 && cam < 64) pr.camera_mask |= uint64_t{1} << cam;
    }
  }
  for (size_t i = 0; i < lab.estimated_markers.size(); ++i) {
    const Eigen::Vector3d& e = lab.estimated_positions[i];
    rec.estimated.push_back({lab.estimated_markers[i], e.x(), e.y(), e.z()});
  }
  rec.parts.resize(lab.parts.size());
  for (size_t i = 0; i < lab.parts.size(); ++i) {
    const auto& p = lab.parts[i];
    PartRecord& pr = rec.parts[i];
    pr.found = p.found;
    pr.rms_mm = static_cast<float>(p.rms_mm);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) pr.rotation[3 * r + c] = p.world_from_part.rotation(r, c);
    for (int k = 0; k < 3; ++k) pr.translation_mm[k] = p.world_from_part.translation[k];
  }

  // 5. Skeleton: joint angles and segment poses from the part poses (docs/skeleton.md); the
  //    solver never throws.
  const int64_t t_skeleton_start = NowNs();
  int64_t bones_valid = 0, bones_estimated = 0;
  if (skeleton_solver_) {
    skeleton::PosesFromLabel(lab, &part_poses_);
    part_poses_.resize(static_cast<size_t>(skeleton_solver_->skeleton().num_parts));
    skeleton_solver_->Solve(part_poses_.data(), &skeleton_frame_);
    FillSegments(skeleton_frame_, &rec.segments);
    for (const auto& b : skeleton_frame_.bones) {
      bones_valid += b.valid;
      bones_estimated += b.valid && b.estimated;
    }
  }
  const int64_t t_skeleton = NowNs();
  prior_ = std::move(lab);
  have_prior_ = true;

  // 6. Tracking.
  if (tracker_) tracker_->Update(f.timestamp_ns, pts, last_angles_, heads_);
  const int64_t t_track = NowNs();

  // Lock step (testing): let the source deliver the next lockstep_frames frames and wait for them.
  if (options_.lockstep_frames > 0) {
    std::unique_lock<std::mutex> lock(gate_mu_);
    granted_ += options_.lockstep_frames;
    gate_cv_.notify_all();
    gate_cv_.wait(lock, [&] { return delivered_ >= granted_ || source_done_ || stop_requested_; });
  }

  out->truth = f.truth;
  out->labeled_ns = t_label;
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    latency_.queue_wait.Add(t_start - w.queued_ns);
    latency_.extract.Add(t_extract - t_start);
    latency_.head_angles.Add(t_angles - t_extract);
    latency_.reconstruct.Add(t_recon - t_angles);
    latency_.label.Add(t_label - t_recon);
    if (skeleton_solver_) {
      latency_.skeleton.Add(t_skeleton - t_skeleton_start);
      skeleton_accuracy_.bone_frames_valid += bones_valid;
      skeleton_accuracy_.bone_frames_estimated += bones_estimated;
    }
    latency_.track.Add(t_track - t_skeleton);
    latency_.compute.Add(t_label - f.available_ns);
    ++window_frames_;
    window_points_ += n;
    for (const auto& p : rec.points) window_labeled_ += p.label >= 0;
    for (int c = 0; c < num_cams; ++c) {
      HeadCounters& h = head_counters_[c];
      const HeadCounters& d = counted[c];
      h.late += d.late;
      h.no_image += d.no_image;
      h.pose_unknown += d.pose_unknown;
      h.waits += d.waits;
      h.wait_timeouts += d.wait_timeouts;
      h.not_waited_unresponsive += d.not_waited_unresponsive;
      h.not_waited_missed += d.not_waited_missed;
      h.wide_gap += d.wide_gap;
      h.held_past_newest += d.held_past_newest;
      h.latched += d.latched;
      h.latch_fallbacks += d.latch_fallbacks;
      h.latch_lost += d.latch_lost;
      h.wait_bound_us = head_wait_[c].BoundNs(cap_ns) / 1000;
    }
  }
  ++processed_;
}

void Studio::OutputLoop() {
  Output out;
  std::string why;
  bool writer_ok = true;
  while (output_.Pop(&out)) {
    if (!options_.take_path.empty() && writer_ok) {
      if (writer_.Append(out.record, &why)) {
        ++recorded_;
      } else {
        // Loud at once (status line, report), said once; then stop the studio or only the
        // recording, as the policy says.
        writer_ok = false;
        recorded_ = writer_.frames_written();  // what the file holds (a failed sync: the frame too)
        const std::string e = "RECORDING STOPPED at frame " + std::to_string(out.record.frame_index) +
                              ": " + why + "; " + std::to_string(recorded_.load()) + " frames recorded" +
                              (options_.stop_on_record_error ? " (stopping the studio)"
                                                             : " (capture and stream go on)");
        {
          std::lock_guard<std::mutex> lock(stats_mu_);
          record_error_ = e;
        }
        record_failed_ = true;
        Error(e);
        if (options_.stop_on_record_error) RequestStop();
      }
    }
    if (on_frame_) on_frame_(out.record);
    if (out.truth) Evaluate(out);
    if (out.truth && truth_solver_) EvaluateSkeleton(out);
    const int64_t t1 = NowNs();
    busy_output_ns_ = ThreadCpuNs();
    std::lock_guard<std::mutex> lock(stats_mu_);
    latency_.output.Add(t1 - out.labeled_ns);
  }
  if (!options_.take_path.empty() && !writer_.Close(&why)) {
    if (writer_ok) record_failed_ = true;
    Error("closing the take: " + why);
  }
  end_ns_ = NowNs();
  {
    std::vector<std::string> states = HeadStates(true);
    std::lock_guard<std::mutex> lock(stats_mu_);
    final_head_states_ = std::move(states);
  }
  finished_ = true;
}

void Studio::Evaluate(const Output& out) {
  const sim::FrameTruth& t = *out.truth;
  const FrameRecord& r = out.record;
  const int M = static_cast<int>(t.points.rows());
  // Views by the cameras whose frame reconstruction used (image on time, head pose known): what
  // reconstruction could have seen. Views by all cameras are counted apart (left-out camera-frames
  // are reported on their own line).
  std::vector<char> in_use(t.cameras.size(), 0);
  for (const CameraRecord& cr : r.cameras)
    if (cr.camera < in_use.size() && cr.state == CameraState::kUsed) in_use[cr.camera] = 1;
  std::vector<int> views(M, 0), views_all(M, 0);
  for (size_t c = 0; c < t.cameras.size(); ++c) {
    const auto& ct = t.cameras[c];
    for (int j = 0; j < M && j < static_cast<int>(ct.flags.size()); ++j) {
      const int drawn = (ct.flags[j] & sim::kDrawn) ? 1 : 0;
      views_all[j] += drawn;
      views[j] += in_use[c] ? drawn : 0;
    }
  }
  // Greedy nearest matching of reconstructed points to present true markers.
  std::vector<int> match_of_point(r.points.size(), -1);
  std::vector<double> match_d(M, std::numeric_limits<double>::infinity());
  std::vector<int> point_of_marker(M, -1);
  const double gate2 = options_.truth_match_mm * options_.truth_match_mm;
  for (size_t i = 0; i < r.points.size(); ++i) {
    const Eigen::Vector3d p(r.points[i].x_mm, r.points[i].y_mm, r.points[i].z_mm);
    int best = -1;
    double bd = gate2;
    for (int j = 0; j < M; ++j) {
      if (!std::isfinite(t.points(j, 0))) continue;
      const double d2 = (Eigen::Vector3d(t.points.row(j).transpose()) - p).squaredNorm();
      if (d2 < bd) {
        bd = d2;
        best = j;
      }
    }
    if (best >= 0 && bd < match_d[best]) {
      if (point_of_marker[best] >= 0) match_of_point[point_of_marker[best]] = -1;
      match_d[best] = bd;
      point_of_marker[best] = static_cast<int>(i);
      match_of_point[i] = best;
    }
  }
  std::lock_guard<std::mutex> lock(stats_mu_);
  Accuracy& a = accuracy_;
  ++a.frames;
  for (int j = 0; j < M; ++j) {
    if (!std::isfinite(t.points(j, 0))) continue;
    const bool in_model = j < static_cast<int>(truth_to_model_.size()) && truth_to_model_[j] >= 0;
    if (!in_model) continue;
    ++a.marker_frames;
    const bool rec_ok = point_of_marker[j] >= 0;
    a.marker_frames_2views_all += views_all[j] >= 2;
    a.marker_frames_2views += views[j] >= 2;
    a.marker_frames_3views += views[j] >= 3;
    a.reconstructed += rec_ok;
    a.reconstructed_2views += rec_ok && views[j] >= 2;
    a.reconstructed_3views += rec_ok && views[j] >= 3;
    if (rec_ok) a.sum_sq_error_mm2 += match_d[j];
  }
  // Findable markers: of parts with >= 3 of their markers reconstructed.
  std::vector<char> reconstructed_marker(model_.num_markers(), 0), findable(model_.num_markers(), 0);
  for (int j = 0; j < M; ++j)
    if (point_of_marker[j] >= 0 && j < static_cast<int>(truth_to_model_.size()) && truth_to_model_[j] >= 0)
      reconstructed_marker[truth_to_model_[j]] = 1;
  for (const label::PartModel& part : model_.parts) {
    int seen = 0;
    for (int mk : part.markers) seen += reconstructed_marker[mk];
    if (seen >= 3)
      for (int mk : part.markers) findable[mk] = 1;
  }
  for (size_t i = 0; i < r.points.size(); ++i) {
    ++a.points;
    const int j = match_of_point[i];
    const int label = r.points[i].label;
    if (j < 0) {
      ++a.ghost_points;
      a.labeled_wrong += label >= 0;
      continue;
    }
    const int truth_label = j < static_cast<int>(truth_to_model_.size()) ? truth_to_model_[j] : -1;
    if (truth_label >= 0 && findable[truth_label]) {
      ++a.findable;
      a.findable_correct += label == truth_label;
    }
    if (label < 0) {
      a.unlabeled_matched += truth_label >= 0;
    } else if (label == truth_label) {
      ++a.labeled_correct;
    } else {
      ++a.labeled_wrong;
    }
  }
  // Estimated markers against the truth of the marker they stand for.
  for (const auto& e : r.estimated) {
    ++a.estimated;
    for (int j = 0; j < M; ++j) {
      if (j < static_cast<int>(truth_to_model_.size()) && truth_to_model_[j] == e.marker &&
          std::isfinite(t.points(j, 0))) {
        a.sum_sq_estimate_error_mm2 +=
            (Eigen::Vector3d(t.points.row(j).transpose()) - Eigen::Vector3d(e.x_mm, e.y_mm, e.z_mm))
                .squaredNorm();
        ++a.estimated_with_truth;
        break;
      }
    }
  }
}

void Studio::EvaluateSkeleton(const Output& out) {
  const sim::FrameTruth& t = *out.truth;
  const std::vector<SegmentRecord>& live = out.record.segments;
  const skeleton::Skeleton& sk = truth_solver_->skeleton();
  if (static_cast<int>(live.size()) != sk.num_bones()) return;
  // The true part poses: rigid fits of the noise-free markers (>= 3 present).
  truth_poses_.resize(static_cast<size_t>(sk.num_parts));
  std::vector<Eigen::Vector3d> local, world;
  for (int p = 0; p < sk.num_parts; ++p) {
    const label::PartModel& part = model_.parts[static_cast<size_t>(p)];
    local.clear();
    world.clear();
    for (size_t i = 0; i < part.markers.size(); ++i) {
      const int j = truth_of_part_marker_[static_cast<size_t>(p)][i];
      if (j < 0 || j >= t.points.rows() || !std::isfinite(t.points(j, 0))) continue;
      local.push_back(part.local_mm[i]);
      world.emplace_back(t.points(j, 0), t.points(j, 1), t.points(j, 2));
    }
    skeleton::PartPose& tp = truth_poses_[static_cast<size_t>(p)];
    tp.found = local.size() >= 3;
    if (tp.found) label::FitRigid(local.data(), world.data(), static_cast<int>(local.size()), &tp.world_from_part);
  }
  truth_solver_->Solve(truth_poses_.data(), &truth_frame_);
  // Joint rotation of bone b (relative to its parent's segment, the root's to the lab frame).
  auto relative = [&](int b, bool truth) -> std::optional<Eigen::Matrix3d> {
    const int parent = sk.bones[static_cast<size_t>(b)].parent;
    auto world = [&](int k) -> std::optional<Eigen::Matrix3d> {
      if (truth) {
        const skeleton::BoneState& s = truth_frame_.bones[static_cast<size_t>(k)];
        if (!s.valid || s.estimated) return std::nullopt;  // the truth is every part found
        return s.world_from_segment;
      }
      const SegmentRecord& s = live[static_cast<size_t>(k)];
      if (!s.valid) return std::nullopt;
      return RowMajor(s.world_from_segment);
    };
    const auto w = world(b);
    if (!w) return std::nullopt;
    if (parent < 0) return Eigen::Matrix3d(sk.world_from_lab.transpose() * *w);
    const auto pw = world(parent);
    if (!pw) return std::nullopt;
    return Eigen::Matrix3d(pw->transpose() * *w);
  };
  std::lock_guard<std::mutex> lock(stats_mu_);
  SkeletonAccuracy& a = skeleton_accuracy_;
  a.frames += truth_frame_.bones[0].valid && !truth_frame_.bones[0].estimated;
  for (int b = 0; b < sk.num_bones(); ++b) {
    const auto rt = relative(b, true), rl = relative(b, false);
    if (!rt || !rl) continue;
    JointErrors& e = live[static_cast<size_t>(b)].estimated ? a.estimated[static_cast<size_t>(b)]
                                                             : a.observed[static_cast<size_t>(b)];
    ++e.frames;
    for (int k = 0; k < 3; ++k) {
      const double d = std::remainder(live[static_cast<size_t>(b)].angles_rad[k] -
                                          truth_frame_.bones[static_cast<size_t>(b)].angles_rad[k],
                                      2 * M_PI) * 180.0 / M_PI;
      e.sum_sq_deg2[k] += d * d;
    }
    const double r = RotationAngleDeg(*rt, *rl);
    e.sum_sq_rot_deg2 += r * r;
  }
}

StatusSnapshot Studio::Status() {
  StatusSnapshot s;
  const int64_t now = NowNs();
  s.elapsed_s = (now - start_ns_) * 1e-9;
  s.frames_in = frames_in_;
  s.processed = processed_;
  s.dropped_input = dropped_input_;
  s.recorded = recorded_;
  s.late_camera_frames = late_cams_;
  s.missing_camera_frames = missing_cams_;
  s.pose_unknown_camera_frames = pose_unknown_cams_;
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    const double dt = (now - window_start_ns_) * 1e-9;
    s.fps = dt > 0 ? window_frames_ / dt : 0;
    s.compute_p50_ns = latency_.compute.WindowPercentileNs(0.5);
    s.compute_p99_ns = latency_.compute.WindowPercentileNs(0.99);
    s.extract_p50_ns = latency_.extract.WindowPercentileNs(0.5);
    s.head_angles_p50_ns = latency_.head_angles.WindowPercentileNs(0.5);
    s.reconstruct_p50_ns = latency_.reconstruct.WindowPercentileNs(0.5);
    s.label_p50_ns = latency_.label.WindowPercentileNs(0.5);
    s.mean_points = window_frames_ ? double(window_points_) / window_frames_ : 0;
    s.mean_labeled = window_frames_ ? double(window_labeled_) / window_frames_ : 0;
    for (LatencyStats* l : {&latency_.compute, &latency_.extract, &latency_.head_angles, &latency_.reconstruct,
                            &latency_.label, &latency_.track, &latency_.queue_wait,
                            &latency_.output, &latency_.skeleton})
      l->ResetWindow();
    window_frames_ = window_points_ = window_labeled_ = 0;
    window_start_ns_ = now;
  }
  s.head_states = HeadStates(true);
  s.head_faults = heads_->fault_count();
  s.recording_error = recording_error();
  return s;
}

std::vector<std::string> Studio::HeadStates(bool remember) {
  std::vector<std::string> out;
  for (int c = 0; c < heads_->num_heads() && c < static_cast<int>(cameras_.size()); ++c) {
    const std::string st = heads_->State(c);
    if (remember && st != "ok") {
      std::lock_guard<std::mutex> lock(stats_mu_);
      if (states_seen_.size() < cameras_.size()) states_seen_.resize(cameras_.size());
      states_seen_[c].insert(st);
    }
    out.push_back(cameras_[c].id() + ":" + (tracker_ ? tracker_->State(c) + (st == "ok" ? "" : "/" + st) : st));
  }
  return out;
}

std::vector<HeadCounters> Studio::head_counters() const {
  std::lock_guard<std::mutex> lock(stats_mu_);
  return head_counters_;
}

std::string Studio::recording_error() const {
  std::lock_guard<std::mutex> lock(stats_mu_);
  return record_error_;
}

std::string Studio::Report() const {
  std::lock_guard<std::mutex> lock(stats_mu_);
  std::ostringstream o;
  char buf[256];
  const double run_s = ((end_ns_ ? end_ns_ : NowNs()) - start_ns_) * 1e-9;
  o << "== ptmocap studio report ==\n";
  o << "source: " << source_->Describe() << "\n";
  std::snprintf(buf, sizeof buf,
                "frames: %lld captured, %lld processed (%.1f fps over %.2f s), %lld dropped at the input, "
                "%lld recorded\n",
                (long long)frames_in_.load(), (long long)processed_.load(),
                run_s > 0 ? processed_ / run_s : 0.0, run_s, (long long)dropped_input_.load(),
                (long long)recorded_.load());
  o << buf;
  std::snprintf(buf, sizeof buf,
                "camera-frames left out: %lld late, %lld without image, %lld with unknown pose\n",
                (long long)late_cams_.load(), (long long)missing_cams_.load(),
                (long long)pose_unknown_cams_.load());
  o << buf;
  // Per head, when anything was left out or not waited for (the cause is on the line).
  for (size_t c = 0; c < head_counters_.size(); ++c) {
    const HeadCounters& h = head_counters_[c];
    if (h.late + h.no_image + h.pose_unknown + h.wait_timeouts + h.not_waited_unresponsive +
            h.not_waited_missed + h.latch_lost == 0)
      continue;
    std::snprintf(buf, sizeof buf,
                  "  %s: left out %lld late, %lld without image, %lld with unknown pose; encoder "
                  "waits %lld (%lld missed the deadline), not waited for %lld (driver not answering) "
                  "+ %lld (silent since a missed deadline)\n",
                  cameras_[c].id().c_str(), (long long)h.late, (long long)h.no_image,
                  (long long)h.pose_unknown, (long long)h.waits, (long long)h.wait_timeouts,
                  (long long)h.not_waited_unresponsive, (long long)h.not_waited_missed);
    o << buf;
  }
  // Where each head's pose came from: its driver's latch at the exposure, or the polled samples.
  {
    std::string latching, polled;
    int64_t latched = 0, fallbacks = 0, lost = 0;
    for (size_t c = 0; c < head_counters_.size() && c < cameras_.size(); ++c) {
      const bool l = options_.use_head_latch && static_cast<int>(c) < heads_->num_heads() &&
                     heads_->Latches(static_cast<int>(c));
      (l ? latching : polled) += " " + cameras_[c].id();
      latched += head_counters_[c].latched;
      fallbacks += head_counters_[c].latch_fallbacks;
      lost += head_counters_[c].latch_lost;
    }
    if (!latching.empty()) {
      std::snprintf(buf, sizeof buf,
                    "head angles from the drivers' position latch at the exposure:%s; %lld camera-frames "
                    "latched, %lld from the polled samples (the latch missed the frame), %lld left out "
                    "(latch read failed or late)",
                    latching.c_str(), (long long)latched, (long long)fallbacks, (long long)lost);
      o << buf;
      std::string per;
      for (size_t c = 0; c < head_counters_.size() && c < cameras_.size(); ++c) {
        const HeadCounters& h = head_counters_[c];
        if (h.latch_fallbacks + h.latch_lost > 0)
          per += " " + cameras_[c].id() + " " + std::to_string(h.latch_fallbacks) + "+" +
                 std::to_string(h.latch_lost);
      }
      if (!per.empty()) o << "; per head polled+left out:" << per;
      o << "\n";
    }
    if (!polled.empty() && heads_->num_heads() > 0) {
      o << "head angles interpolated between polled encoder samples:" << polled
        << (options_.use_head_latch ? " (no position latch with an edge counter in the register map, "
                                      "or heads without a driver)\n"
                                    : " (the position latch is off)\n");
    }
  }
  // Poses used but doubtful: what a loaded machine costs in accuracy, said where it happened.
  {
    int64_t wide = 0, held = 0;
    std::string where;
    for (size_t c = 0; c < head_counters_.size(); ++c) {
      const HeadCounters& h = head_counters_[c];
      wide += h.wide_gap;
      held += h.held_past_newest;
      if (h.wide_gap + h.held_past_newest > 0)
        where += " " + cameras_[c].id() + " " + std::to_string(h.wide_gap) + "+" +
                 std::to_string(h.held_past_newest);
    }
    if (wide + held > 0) {
      std::snprintf(buf, sizeof buf,
                    "head pose doubtful: %lld camera-frames interpolated across an encoder gap > %.1f ms, "
                    "%lld held past the newest sample by > %.1f ms (the poller fell behind: expect ghosts and mm-class "
                    "errors around them); per head gap+held:",
                    (long long)wide, options_.doubtful_encoder_gap_ms, (long long)held,
                    options_.doubtful_encoder_gap_ms / 2);
      o << buf << where << "\n";
    }
  }
  if (!final_head_states_.empty()) {
    o << "heads at the end:";
    for (const auto& h : final_head_states_) o << " " << h;
    o << "\n";
  }
  for (size_t c = 0; c < states_seen_.size(); ++c)
    if (!states_seen_[c].empty()) {
      o << "  " << cameras_[c].id() << " was:";
      for (const auto& st : states_seen_[c]) o << " " << st;
      o << "\n";
    }
  o << "latency (p50 / p99 / max):\n";
  auto line = [&](const char* name, const LatencyStats& l) {
    std::snprintf(buf, sizeof buf, "  %-34s %9.1f us %9.1f us %9.1f us\n", name,
                  l.PercentileNs(0.5) / 1e3, l.PercentileNs(0.99) / 1e3, l.max_ns() / 1e3);
    o << buf;
  };
  line("compute (image available->labeled)", latency_.compute);
  line("  queue wait", latency_.queue_wait);
  line("  extraction (all cameras)", latency_.extract);
  line("  head angles (latch / encoder wait)", latency_.head_angles);
  line("  reconstruction", latency_.reconstruct);
  line("  labeling", latency_.label);
  if (options_.skeleton) line("skeleton (labeled->joint angles)", latency_.skeleton);
  line("tracking", latency_.track);
  line("output (labeled->recorded)", latency_.output);
  if (run_s > 0) {
    std::snprintf(buf, sizeof buf,
                  "CPU time / run time: source thread %.0f%%, processing thread %.0f%% (+ extraction "
                  "helper), output thread %.0f%%\n",
                  100.0 * busy_source_ns_ * 1e-9 / run_s, 100.0 * busy_process_ns_ * 1e-9 / run_s,
                  100.0 * busy_output_ns_ * 1e-9 / run_s);
    o << buf;
  }
  const Accuracy& a = accuracy_;
  if (a.frames > 0) {
    auto pct = [](int64_t num, int64_t den) { return den > 0 ? 100.0 * num / den : 0.0; };
    o << "accuracy against the simulator's ground truth (" << a.frames << " frames):\n";
    std::snprintf(buf, sizeof buf,
                  "  marker-frames reconstructed: %.2f%% of all present, %.2f%% of those seen by >=2 "
                  "cameras in use, %.2f%% of those seen by >=3 in use\n",
                  pct(a.reconstructed, a.marker_frames), pct(a.reconstructed_2views, a.marker_frames_2views),
                  pct(a.reconstructed_3views, a.marker_frames_3views));
    o << buf;
    std::snprintf(buf, sizeof buf,
                  "  marker-frames seen by >=2 cameras: %.2f%% (by >=2 in use: %.2f%%), by >=3 in use: %.2f%%\n",
                  pct(a.marker_frames_2views_all, a.marker_frames), pct(a.marker_frames_2views, a.marker_frames),
                  pct(a.marker_frames_3views, a.marker_frames));
    o << buf;
    std::snprintf(buf, sizeof buf, "  3D RMS error: %.3f mm; ghost points: %.3f%% of %lld points\n",
                  a.reconstructed ? std::sqrt(a.sum_sq_error_mm2 / a.reconstructed) : 0.0,
                  pct(a.ghost_points, a.points), (long long)a.points);
    o << buf;
    const int64_t labeled = a.labeled_correct + a.labeled_wrong;
    std::snprintf(buf, sizeof buf,
                  "  labeling: %.2f%% of matched points correctly labeled, %.3f%% of labeled points "
                  "wrong, %lld matched points unlabeled\n",
                  pct(a.labeled_correct, a.labeled_correct + a.unlabeled_matched + a.labeled_wrong),
                  pct(a.labeled_wrong, labeled), (long long)a.unlabeled_matched);
    o << buf;
    std::snprintf(buf, sizeof buf,
                  "  labeling, markers of parts with >= 3 reconstructed: %.2f%% correctly labeled (of %lld)\n",
                  pct(a.findable_correct, a.findable), (long long)a.findable);
    o << buf;
    // Most estimates fill the source take's own gaps, where the simulator has no truth either:
    // say how many the RMS error is over.
    if (a.estimated_with_truth > 0) {
      std::snprintf(buf, sizeof buf,
                    "  estimated missing markers: %lld; %lld of them present in the simulated scene, RMS error %.2f mm "
                    "(the others stand in for gaps of the source take)\n",
                    (long long)a.estimated, (long long)a.estimated_with_truth,
                    std::sqrt(a.sum_sq_estimate_error_mm2 / a.estimated_with_truth));
      o << buf;
    } else if (a.estimated > 0) {
      std::snprintf(buf, sizeof buf,
                    "  estimated missing markers: %lld, none present in the simulated scene (no truth to compare)\n",
                    (long long)a.estimated);
      o << buf;
    }
  }
  if (options_.skeleton) {
    const skeleton::Skeleton& sk = *options_.skeleton;
    const SkeletonAccuracy& s = skeleton_accuracy_;
    std::snprintf(buf, sizeof buf,
                  "skeleton: %d bones (root %s), %lld bone-frames posed, %lld of them estimated (part not found)\n",
                  sk.num_bones(), sk.bones[0].name.c_str(), (long long)s.bone_frames_valid,
                  (long long)s.bone_frames_estimated);
    o << buf;
    if (s.frames > 0) {
      o << "  joint-angle error against the simulator's truth (" << s.frames
        << " frames; deg, RMS of q0 q1 q2 / of the joint rotation, bone-frames), observed | estimated:\n";
      auto rms = [](double sum, int64_t n) { return n > 0 ? std::sqrt(sum / n) : 0.0; };
      for (int b = 0; b < sk.num_bones(); ++b) {
        const JointErrors& ob = s.observed[static_cast<size_t>(b)];
        const JointErrors& es = s.estimated[static_cast<size_t>(b)];
        std::snprintf(buf, sizeof buf,
                      "    %-12s %7.2f %7.2f %7.2f / %7.2f %6lld | %7.2f %7.2f %7.2f / %7.2f %6lld\n",
                      sk.bones[static_cast<size_t>(b)].name.c_str(), rms(ob.sum_sq_deg2[0], ob.frames),
                      rms(ob.sum_sq_deg2[1], ob.frames), rms(ob.sum_sq_deg2[2], ob.frames),
                      rms(ob.sum_sq_rot_deg2, ob.frames), (long long)ob.frames, rms(es.sum_sq_deg2[0], es.frames),
                      rms(es.sum_sq_deg2[1], es.frames), rms(es.sum_sq_deg2[2], es.frames),
                      rms(es.sum_sq_rot_deg2, es.frames), (long long)es.frames);
        o << buf;
      }
    }
  }
  for (const auto& e : errors_) o << "error: " << e << "\n";
  return o.str();
}

}  // namespace ptm::studio
