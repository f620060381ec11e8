// The realtime studio pipeline: capture -> per-camera extraction (in parallel) -> head angles at
// the exposure time -> reconstruction -> threaded labeling -> part poses -> skeleton (joint
// angles, when StudioOptions::skeleton is set) -> tracking -> outputs
// (crash-safe take recording, stream publishing, accuracy against the simulator's truth).
//
// Threads: the source thread (rendering or capture) hands complete frames to the processing
// thread through a bounded queue. When processing falls behind, a frame that finds the queue full
// is dropped at the input and counted (the default: latency stays low), or, with every_frame,
// the source waits (every frame is processed, late; a recording session). The processing thread
// extracts every camera of a frame on a small pool, then runs the rest serially (each stage is
// tens of microseconds) and hands the frame's record to the output thread, which writes the take
// (flushed every N frames) and publishes it. Every queue is bounded: memory never grows.
//
// Latency accounting: each frame carries its mid-exposure time, the steady-clock time its last
// camera image became available, and the time each stage finished. "Compute latency" is from
// available to labeled output (what the vendors quote); queue wait is reported separately.
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "ptm/extract/extract.h"
#include "ptm/geometry/camera.h"
#include "ptm/label/labeler.h"
#include "ptm/reconstruct/encoder.h"
#include "ptm/reconstruct/reconstruct.h"
#include "ptm/skeleton/skeleton.h"
#include "ptm/studio/bounded_queue.h"
#include "ptm/studio/frame_record.h"
#include "ptm/studio/latency.h"
#include "ptm/studio/sources.h"
#include "ptm/studio/take_writer.h"

namespace ptm::studio {

// Aims the heads from the reconstructed markers; called once per processed frame.
class Tracker {
 public:
  virtual ~Tracker() = default;
  virtual void Update(int64_t timestamp_ns, const std::vector<Eigen::Vector3d>& points,
                      const std::vector<Eigen::Vector2d>& measured_angles, HeadSystem* heads) = 0;
  // Short state of head c for the status line ("track", "hold", "search", ...).
  virtual std::string State(int c) const = 0;
};

struct StudioOptions {
  // Threads extracting the cameras of a frame (including the processing thread).
  int extract_threads = 2;
  // Capacity of the input queue, frames.
  int queue_depth = 8;
  // Process every frame (late) instead of dropping at the input when behind.
  bool every_frame = false;
  // Use the previous frame's labels as a temporal prior (re-confirmed every frame).
  bool use_prior = true;
  // Encoder interpolation: a sample gap wider than this makes the pose unknown, ms.
  double max_encoder_gap_ms = 25.0;
  // ... and so does a frame time further than this outside the samples, ms.
  double max_encoder_extrapolation_ms = 6.0;
  // A pose interpolated across a sample gap wider than this, or held past the newest sample by
  // more than half of it, is used but counted as doubtful in the report (a starved poller;
  // 3 periods at 500 Hz), ms.
  double doubtful_encoder_gap_ms = 6.0;
  // Longest wait for an encoder sample after the exposure from an asynchronous head system, ms.
  // Each head is waited for at most its own recent bound (HeadWait), all heads at once; a head
  // that is not responsive, or missed its last deadline and has not answered since, is not
  // waited for.
  double max_encoder_wait_ms = 5.0;
  // Take a head's pose at the exposure from its driver's position latch when it has one
  // (HeadSystem::Latches): the frame waits (at most as for an encoder sample) for one latch
  // read, not for the next polled sample. A frame the latch missed falls back to the polled
  // samples received so far (interpolated or extrapolated, not waited for); a latch read that
  // fails or does not come in time leaves that head's camera out.
  bool use_head_latch = true;
  // Testing: extra busy time spent in the processing stage per frame, us.
  int64_t slow_stage_us = 0;
  // Testing: lock step with the source (0 = off). After each frame the processing stage lets
  // the source deliver exactly this many more frames and waits until it has, so which frames are
  // dropped at the input (more than the queue's room: the stage is that slow) and what the heads
  // were commanded before each frame do not depend on the machine's load. With every_frame 0 or
  // 1 (nothing is dropped then: more would wait on a full queue).
  int lockstep_frames = 0;
  // A take write error (disk full, I/O error) stops the studio (true) or only the recording,
  // capture and the stream going on (false). Either way it is on the status line and in the
  // report at once and the exit status says so.
  bool stop_on_record_error = true;
  // Take file to record into; empty = no recording.
  std::string take_path;
  // Flush the take every this many frames.
  int flush_every_frames = 262;
  // Free JSON object stored in the take's header.
  std::string take_metadata_json = "{}";
  // A reconstructed point within this distance of a true marker matches it (accuracy), mm.
  double truth_match_mm = 15.0;
  ExtractOptions extract;
  ReconstructOptions reconstruct;
  label::LabelerOptions label;
  // The live skeleton stage (after labeling, on the processing thread): joint angles and segment
  // poses of this skeleton every frame, in FrameRecord::segments. nullopt: no skeleton stage.
  std::optional<skeleton::Skeleton> skeleton;
};

struct StageLatency {
  // head_angles: the head poses at the exposure time, including the bounded wait for an encoder
  // sample after it (max_encoder_wait_ms); reconstruct: the reconstruction itself.
  // skeleton: the skeleton stage (part poses -> joint angles and segment poses).
  LatencyStats extract, head_angles, reconstruct, label, track, compute, queue_wait, output, skeleton;
};

// Joint-angle error of the live skeleton against the same skeleton solved on the simulator's
// true part poses (rigid fits of the noise-free markers), per bone. "observed": the bone's part
// was found live; "estimated": posed by the whole-skeleton fit. Degrees, wrapped to +-180.
struct JointErrors {
  int64_t frames = 0;
  double sum_sq_deg2[3] = {0, 0, 0};  // per angle q0, q1, q2
  double sum_sq_rot_deg2 = 0.0;       // the angle of the rotation between true and live joint rotations
};
struct SkeletonAccuracy {
  std::vector<JointErrors> observed, estimated;  // per bone
  int64_t frames = 0;                 // frames with the true skeleton's root posed
  int64_t bone_frames_valid = 0, bone_frames_estimated = 0;  // live, over all processed frames
};

// Accuracy against the simulator's ground truth (simulated sources only).
struct Accuracy {
  int64_t frames = 0;
  int64_t marker_frames = 0;         // present markers (of the body model)
  int64_t marker_frames_2views_all = 0;  // ... drawn in >= 2 cameras
  // ... drawn in >= 2 (3) cameras in use: image on time and head pose known, so reconstruction
  // used the camera-frame (a late or pose-unknown camera-frame is left out and counted apart).
  int64_t marker_frames_2views = 0;
  int64_t marker_frames_3views = 0;
  int64_t reconstructed = 0;         // present markers with a reconstructed point
  int64_t reconstructed_2views = 0;  // ... among those drawn in >= 2 cameras in use
  int64_t reconstructed_3views = 0;
  double sum_sq_error_mm2 = 0.0;
  int64_t points = 0;                // reconstructed points
  int64_t ghost_points = 0;          // points matching no true marker
  int64_t labeled_correct = 0;       // matched points with the right label
  int64_t labeled_wrong = 0;         // labeled points with a wrong label (incl. ghosts)
  int64_t unlabeled_matched = 0;     // matched points left unlabeled
  // Matched points of markers whose part has >= 3 markers reconstructed (the labeling goal's
  // "findable" markers), and those of them labeled right.
  int64_t findable = 0, findable_correct = 0;
  int64_t estimated = 0;             // estimated missing markers
  double sum_sq_estimate_error_mm2 = 0.0;
  int64_t estimated_with_truth = 0;
};

// Per head: its camera-frames left out and why, and the pipeline's waits for its encoders.
struct HeadCounters {
  int64_t late = 0, no_image = 0, pose_unknown = 0;  // camera-frames left out
  int64_t waits = 0;           // frames the pipeline waited for a sample after the exposure
  int64_t wait_timeouts = 0;   // ... of which the head missed its deadline
  int64_t not_waited_unresponsive = 0;  // not waited for: the driver is not answering
  int64_t not_waited_missed = 0;  // not waited for: missed its last deadline, silent since
  int64_t wait_bound_us = 0;   // its current wait bound
  // Camera-frames used with a doubtful pose: interpolated across a gap wider than
  // doubtful_encoder_gap_ms, or held past the newest sample by more than half of it.
  int64_t wide_gap = 0, held_past_newest = 0;
  // Position latch (use_head_latch, a head that latches): camera-frames posed from the latch,
  // from the polled samples because the latch missed the frame (or max_encoder_wait_ms is 0 and
  // it was not read yet), and left out because the latch read failed or did not come in time
  // (counted in pose_unknown too).
  int64_t latched = 0, latch_fallbacks = 0, latch_lost = 0;
};

// The bound on one head's wait for an encoder sample after an exposure: the largest of its
// recent lags (exposure -> first sample after it seen), plus a margin, never above the cap. A
// missed deadline counts as a lag of the cap, so a head that turned slow gets the full wait
// back for a while.
class HeadWait {
 public:
  static constexpr int kWindow = 32;
  int64_t BoundNs(int64_t cap_ns) const;
  void Observe(int64_t lag_ns);

 private:
  int64_t lags_[kWindow] = {};
  int count_ = 0, next_ = 0;
};

struct StatusSnapshot {
  double elapsed_s = 0;
  int64_t frames_in = 0, processed = 0, dropped_input = 0, recorded = 0;
  int64_t late_camera_frames = 0, missing_camera_frames = 0, pose_unknown_camera_frames = 0;
  double fps = 0;  // processed frames per second over the last window
  int64_t compute_p50_ns = 0, compute_p99_ns = 0;  // last window
  int64_t extract_p50_ns = 0, head_angles_p50_ns = 0, reconstruct_p50_ns = 0, label_p50_ns = 0;
  double mean_points = 0, mean_labeled = 0;  // per frame, last window
  std::vector<std::string> head_states;
  int64_t head_faults = 0;
  // Non-empty once a take write failed: "RECORDING STOPPED at frame N: <why>; M frames recorded".
  std::string recording_error;
};

class Studio {
 public:
  // `cameras`: the models reconstruction uses (nominal or calibrated; their angles are ignored).
  // `truth_to_model`: for simulated sources, the body-model marker index of each simulated
  // marker (-1 if not in the model); empty otherwise.
  Studio(FrameSource* source, HeadSystem* heads, std::vector<Camera> cameras,
         label::BodyModel model, std::vector<int> truth_to_model, StudioOptions options);
  ~Studio();

  void SetTracker(Tracker* tracker) { tracker_ = tracker; }
  // Called on the output thread with every processed frame (stream publishing).
  void SetFrameCallback(std::function<void(const FrameRecord&)> fn) { on_frame_ = std::move(fn); }

  // Opens the take (if any) and starts the threads. False with *why if the take cannot be created.
  bool Start(std::string* why);
  // Stops capture; the pipeline drains what is queued, flushes the take and the threads end.
  void RequestStop();
  // Waits for the threads; true if the source ended by itself (not an error).
  void Wait();
  bool running() const { return running_; }
  // True once the output thread has finished (the source ended or was stopped, all drained).
  bool finished() const { return finished_; }

  StatusSnapshot Status();
  std::string Report() const;
  const Accuracy& accuracy() const { return accuracy_; }
  const StageLatency& latency() const { return latency_; }
  const SkeletonAccuracy& skeleton_accuracy() const { return skeleton_accuracy_; }
  int64_t processed() const { return processed_; }
  int64_t dropped_input() const { return dropped_input_; }
  int64_t recorded() const { return recorded_; }
  std::vector<std::string> errors() const;
  std::vector<HeadCounters> head_counters() const;
  // Empty, or what stopped the recording (see StatusSnapshot::recording_error).
  std::string recording_error() const;
  bool recording_failed() const { return record_failed_; }

 private:
  struct Work {
    SourceFrame frame;
    int64_t queued_ns = 0;
  };
  struct Output {
    FrameRecord record;
    std::shared_ptr<const sim::FrameTruth> truth;
    std::vector<int> estimated_markers;
    int64_t labeled_ns = 0;
  };
  void SourceLoop();
  void ProcessLoop();
  void OutputLoop();
  void Process(Work& work, Output* out);
  void Evaluate(const Output& out);
  void EvaluateSkeleton(const Output& out);
  void Error(const std::string& e);
  // "cam0:track/disabled" per head; `remember` adds the states that are not ok to states_seen_.
  std::vector<std::string> HeadStates(bool remember);

  FrameSource* source_;
  HeadSystem* heads_;
  std::vector<Camera> cameras_;
  label::BodyModel model_;
  std::vector<int> truth_to_model_;
  StudioOptions options_;
  Tracker* tracker_ = nullptr;
  std::function<void(const FrameRecord&)> on_frame_;

  std::unique_ptr<label::ThreadPool> extract_pool_;
  std::vector<MarkerExtractor> extractors_;
  std::vector<std::vector<Blob>> blobs_;
  std::unique_ptr<Reconstructor> reconstructor_;
  std::unique_ptr<label::Labeler> labeler_;
  std::unique_ptr<skeleton::SkeletonSolver> skeleton_solver_;  // processing thread
  std::vector<skeleton::PartPose> part_poses_;
  skeleton::SkeletonFrame skeleton_frame_;
  std::unique_ptr<skeleton::SkeletonSolver> truth_solver_;  // output thread (Evaluate)
  std::vector<skeleton::PartPose> truth_poses_;
  skeleton::SkeletonFrame truth_frame_;
  std::vector<std::vector<int>> truth_of_part_marker_;  // per part, per marker: truth index or -1
  label::LabelResult prior_;
  bool have_prior_ = false;
  std::vector<std::vector<EncoderSample>> encoder_;  // recent samples per camera
  std::vector<Eigen::Vector2d> last_angles_;
  std::vector<HeadWait> head_wait_;          // processing thread only
  std::vector<char> missed_;                 // the head missed its last deadline ...
  std::vector<int64_t> missed_newest_ns_;    // ... with this newest sample
  std::vector<HeadCounters> head_counters_;  // guarded by stats_mu_

  // Lock step (StudioOptions::lockstep_frames).
  std::mutex gate_mu_;
  std::condition_variable gate_cv_;
  int64_t granted_ = 1, delivered_ = 0;
  bool source_done_ = false, stop_requested_ = false;

  std::atomic<bool> record_failed_{false};
  std::string record_error_;  // guarded by stats_mu_
  std::vector<std::set<std::string>> states_seen_;  // per head, states not ok; stats_mu_
  std::vector<std::string> final_head_states_;      // when the output thread ended; stats_mu_

  BoundedQueue<Work> input_;
  BoundedQueue<Output> output_;
  TakeWriter writer_;
  std::thread source_thread_, process_thread_, output_thread_;
  std::atomic<bool> running_{false};
  std::atomic<bool> finished_{false};
  int64_t start_ns_ = 0, end_ns_ = 0;

  std::atomic<int64_t> frames_in_{0}, dropped_input_{0}, processed_{0}, recorded_{0};
  std::atomic<int64_t> late_cams_{0}, missing_cams_{0}, pose_unknown_cams_{0};
  mutable std::mutex stats_mu_;  // latency_, window stats, accuracy_, errors_
  StageLatency latency_;
  Accuracy accuracy_;
  SkeletonAccuracy skeleton_accuracy_;
  int64_t window_frames_ = 0, window_points_ = 0, window_labeled_ = 0;
  int64_t window_start_ns_ = 0;
  std::vector<std::string> errors_;
  int64_t busy_source_ns_ = 0, busy_process_ns_ = 0, busy_output_ns_ = 0;
};

}  // namespace ptm::studio
