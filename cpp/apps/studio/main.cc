// ptmocap-studio: the realtime studio.
//
//   ptmocap-studio                      the simulated studio on its embedded default, 20 s
//   ptmocap-studio --seconds 60 --every-frame --take-dir takes/session1
//   ptmocap-studio --help
//
// Set-up happens first and entirely in Python (ptmocap.studio_app.prepare: the command line, the
// studio YAML, the motion, the body model), so a configuration error is reported before any
// hardware is touched. Then the interpreter's lock is released and the C++ pipeline runs:
// capture -> extraction -> reconstruction -> labeling -> poses -> skeleton -> tracking -> take +
// stream.
// SIGINT / SIGTERM stop capture, drain, flush the take, hold then disable the heads, exit 0.
#include <pybind11/embed.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <string>
#include <thread>

#include <Eigen/Geometry>

#include "ptm/hw/tracking.h"
#include "ptm/studio/fixed_heads.h"
#include "ptm/studio/modbus_heads.h"
#ifdef PTM_HAVE_GENICAM
#include "ptm/studio/genicam_source.h"
#endif
#include "ptm/studio/pipeline.h"
#include "ptm/stream/server.h"

namespace py = pybind11;
using namespace ptm;

namespace {

std::atomic<int> g_signal{0};
void OnSignal(int sig) { g_signal = sig; }

std::string ExeDir() {
  char buf[4096];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) return ".";
  std::string p(buf, static_cast<size_t>(n));
  return p.substr(0, p.find_last_of('/'));
}

// The tracking controller of ptm/hw (prediction over the latency, inverse pointing through the
// DH chain, velocity/acceleration limits, dead-band, search when lost) driving the head system.
class HwTracker : public studio::Tracker {
 public:
  HwTracker(const std::vector<Camera>& cameras, const std::vector<Eigen::Vector2d>& home,
            const hw::TrackingOptions& options)
      : controller_(Heads(cameras), home, options) {}

  void Update(int64_t t_ns, const std::vector<Eigen::Vector3d>& points,
              const std::vector<Eigen::Vector2d>& measured, studio::HeadSystem* heads) override {
    PointsX3 m(static_cast<Eigen::Index>(points.size()), 3);
    for (size_t i = 0; i < points.size(); ++i) m.row(static_cast<Eigen::Index>(i)) = points[i].transpose();
    // A head that is not aimable (link down, servo off, alarm, not following) is left out of
    // the tracking until it recovers, and not commanded.
    for (int c = 0; c < controller_.num_cameras() && c < heads->num_heads(); ++c)
      controller_.SetAvailable(c, heads->Aimable(c));
    const auto& cmds = controller_.Update(m, t_ns, measured);
    for (size_t c = 0; c < cmds.size(); ++c)
      if (cmds[c].available) heads->Command(static_cast<int>(c), cmds[c].pan_rad, cmds[c].tilt_rad);
    controller_.ClearLog();
  }
  std::string State(int) const override { return hw::TrackModeName(controller_.mode()); }

 private:
  static std::vector<PanTiltHead> Heads(const std::vector<Camera>& cams) {
    std::vector<PanTiltHead> h;
    for (const auto& c : cams) h.push_back(c.head());
    return h;
  }
  hw::TrackingController controller_;
};

// The QTM RT stream's model: labels, the labeling element model's links as bones, parts as
// 6D bodies, the pan-tilt cameras, the skeleton (segments = bones, the rest offsets).
stream::Parameters StreamParameters(const label::BodyModel& m, const std::vector<Camera>& cams,
                                    double rate, const std::optional<skeleton::Skeleton>& sk) {
  stream::Parameters p;
  p.frequency_hz = rate;
  p.labels = m.marker_names;
  for (const auto& l : m.links)
    for (const auto& b : l.bands)
      if (b.marker_a >= 0 && b.marker_b >= 0)
        p.bones.emplace_back(m.marker_names[b.marker_a], m.marker_names[b.marker_b]);
  for (const auto& part : m.parts) {
    stream::BodyDefinition d;
    d.name = part.name;
    for (size_t i = 0; i < part.markers.size(); ++i) {
      d.point_names.push_back(m.marker_names[part.markers[i]]);
      d.points_mm.push_back({part.local_mm[i].x(), part.local_mm[i].y(), part.local_mm[i].z()});
    }
    p.bodies.push_back(std::move(d));
  }
  for (size_t c = 0; c < cams.size(); ++c) {
    stream::CameraInfo ci;
    ci.id = static_cast<int>(c) + 1;
    const Rigidd w = cams[c].head().WorldFromCam(cams[c].pan(), cams[c].tilt());
    for (int k = 0; k < 3; ++k) ci.position_mm[k] = w.t[k];
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) ci.rotation[3 * r + k] = w.R(r, k);
    ci.pan_rad = cams[c].pan();
    ci.tilt_rad = cams[c].tilt();
    ci.width = cams[c].intrinsics().width;
    ci.height = cams[c].intrinsics().height;
    ci.focal_px = cams[c].intrinsics().alpha;
    p.cameras.push_back(ci);
  }
  if (sk) {
    stream::SkeletonDefinition d;
    d.name = "ptmocap";
    for (size_t b = 0; b < sk->bones.size(); ++b) {
      const skeleton::Bone& bone = sk->bones[b];
      stream::SkeletonSegmentDefinition s;
      s.name = bone.name;
      s.id = static_cast<uint32_t>(b) + 1;
      s.parent = bone.parent;
      for (int k = 0; k < 3; ++k) s.offset_mm[k] = bone.offset_in_parent_segment[k];
      d.segments.push_back(s);
    }
    p.skeletons.push_back(std::move(d));
  }
  return p;
}

stream::Frame StreamFrame(const studio::FrameRecord& r, int num_markers) {
  stream::Frame f;
  f.frame_number = static_cast<uint32_t>(r.frame_index);
  f.timestamp_us = r.timestamp_ns / 1000;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  f.points_mm.assign(num_markers, {nan, nan, nan});
  f.residuals_mm.assign(num_markers, nan);
  for (const auto& p : r.points) {
    if (p.label >= 0 && p.label < num_markers) {
      f.points_mm[p.label] = {p.x_mm, p.y_mm, p.z_mm};
      f.residuals_mm[p.label] = p.rms_mm;
    } else {
      f.unlabeled_mm.push_back({p.x_mm, p.y_mm, p.z_mm});
    }
  }
  for (const auto& p : r.parts) {
    stream::BodyPose b;
    if (p.found) {
      b.position_mm = {p.translation_mm[0], p.translation_mm[1], p.translation_mm[2]};
      b.rotation = p.rotation;
      b.residual_mm = p.rms_mm;
    } else {
      b.position_mm = {nan, nan, nan};
      b.residual_mm = nan;
    }
    f.bodies.push_back(b);
  }
  if (!r.segments.empty()) {
    stream::SkeletonPose sp;
    for (const auto& s : r.segments) {
      stream::SegmentPose pose;
      if (s.valid) {
        pose.position_mm = s.joint_mm;
        Eigen::Matrix3d m;
        for (int i = 0; i < 3; ++i)
          for (int k = 0; k < 3; ++k) m(i, k) = s.world_from_segment[3 * i + k];
        const Eigen::Quaterniond q(m);
        pose.rotation_xyzw = {q.x(), q.y(), q.z(), q.w()};
      } else {
        pose.position_mm = {nan, nan, nan};
        pose.rotation_xyzw = {nan, nan, nan, nan};
      }
      sp.segments.push_back(pose);
    }
    f.skeletons.push_back(std::move(sp));
  }
  return f;
}

void PrintStatus(const studio::StatusSnapshot& s, bool tty) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "[%6.1f s] %6.1f fps | frames %lld dropped %lld | compute p50 %.0f us p99 %.0f us "
                "(extract %.0f, angles %.0f, recon %.0f, label %.0f) | points %.1f labeled %.1f | cams left out: "
                "late %lld, no image %lld, pose unknown %lld | heads",
                s.elapsed_s, s.fps, (long long)s.processed, (long long)s.dropped_input,
                s.compute_p50_ns / 1e3, s.compute_p99_ns / 1e3, s.extract_p50_ns / 1e3, s.head_angles_p50_ns / 1e3,
                s.reconstruct_p50_ns / 1e3, s.label_p50_ns / 1e3, s.mean_points, s.mean_labeled,
                (long long)s.late_camera_frames, (long long)s.missing_camera_frames,
                (long long)s.pose_unknown_camera_frames);
  std::string line = buf;
  for (const auto& h : s.head_states) line += " " + h;
  if (s.head_faults) line += " | driver faults " + std::to_string(s.head_faults);
  if (!s.recording_error.empty()) line += " | " + s.recording_error;
  std::fprintf(stderr, tty ? "\r\033[K%s" : "%s\n", line.c_str());
  std::fflush(stderr);
}

int Run(const py::dict& spec) {
  const py::dict opt = spec["options"];
  const double rate = spec["frame_rate_hz"].cast<double>();
  const double seconds = opt["seconds"].cast<double>();
  const bool paced = opt["paced"].cast<bool>();
  const int64_t max_frames = seconds > 0 ? static_cast<int64_t>(seconds * rate + 0.5) : 0;
  const std::string source_kind = spec["args"]["source"].cast<std::string>();

  std::vector<Camera> cameras;
  // ptmocap.Camera objects themselves (intrinsics, DH head, joint limits): cast, not read by key.
  for (const auto& c : spec["cameras"]) cameras.push_back(c.cast<Camera>());
  std::vector<Eigen::Vector2d> home;
  for (const auto& h : spec["home"]) {
    const auto v = h.cast<std::vector<double>>();
    home.emplace_back(v[0], v[1]);
  }
  for (size_t i = 0; i < cameras.size(); ++i) cameras[i].SetAngles(home[i].x(), home[i].y());
  // The body model as ptmocap.label.BodyModel.to_core() built it, every field (per-marker
  // tolerances and noise, joints, rotation priors, up) as `ptmocap label` uses it.
  label::BodyModel model = spec["model"].cast<label::BodyModel>();
  const auto truth_to_model = spec["truth_to_model"].cast<std::vector<int>>();

  studio::SourceFaults faults;
  const py::dict f = spec["faults"];
  faults.stop_camera = f["stop_camera"].cast<int>();
  faults.stop_after_frames = f["stop_after_frames"].cast<int64_t>();
  faults.late_camera = f["late_camera"].cast<int>();
  faults.late_ms = f["late_ms"].cast<double>();
  faults.late_every = f["late_every"].cast<int>();

  std::unique_ptr<studio::FrameSource> source;
  studio::HeadSystem* heads = nullptr;
  std::unique_ptr<sim::SimStudio> sim_studio;
  std::vector<double> motion;
  std::vector<sim::MotorPair> motors;
  int num_markers = 0;
  if (source_kind == "sim" || source_kind == "replay") {
    std::vector<Camera> truth;
    for (const auto& c : spec["true_cameras"]) truth.push_back(c.cast<Camera>());
    for (const auto& m : spec["motors"]) {
      const py::tuple t = m.cast<py::tuple>();
      motors.push_back({t[0].cast<sim::MotorAxisOptions>(), t[1].cast<sim::MotorAxisOptions>()});
    }
    std::vector<sim::Capsule> caps;
    for (const auto& c : spec["capsules"]) {
      const py::tuple t = c.cast<py::tuple>();
      caps.push_back({t[0].cast<std::vector<int>>(), t[1].cast<std::vector<int>>(), t[2].cast<double>()});
    }
    sim_studio = std::make_unique<sim::SimStudio>(truth, motors, home,
                                                  spec["sim_options"].cast<sim::SimStudioOptions>(), caps);
    const auto arr = py::array_t<double, py::array::c_style | py::array::forcecast>(spec["motion"]);
    num_markers = static_cast<int>(arr.shape(1));
    motion.assign(arr.data(), arr.data() + arr.size());
  }
  std::unique_ptr<HwTracker> tracker;
  const auto tracking = spec["tracking"].cast<hw::TrackingOptions>();  // the `tracking` section
  std::unique_ptr<studio::ModbusHeads> modbus;
  std::unique_ptr<studio::FixedHeads> fixed_heads;  // cameras without a pan-tilt head
  std::unique_ptr<studio::FrameSource> fixed_source;  // ... their frames posed at home
  // Each camera's register map as its YAML driver block names it, on every source.
  std::vector<hw::RegisterMap> register_maps;
  for (const auto& m : spec["register_maps"]) register_maps.push_back(m.cast<hw::RegisterMap>());
  if (source_kind == "sim") {
    auto s = std::make_unique<studio::SimStudioSource>(std::move(sim_studio), std::move(motion),
                                                       num_markers, paced, max_frames, faults);
    heads = s.get();
    if (opt["modbus_heads"].cast<bool>()) {
      std::vector<std::string> ids;
      for (const auto& c : cameras) ids.push_back(c.id());
      std::string why;
      modbus = studio::ModbusHeads::Simulated(ids, motors, home, cameras, {}, &why, register_maps);
      if (!modbus) {
        std::fprintf(stderr, "ptmocap-studio: error: %s\n", why.c_str());
        return 1;
      }
      studio::ModbusHeads* mh = modbus.get();
      s->SetExternalHeads([mh](int c, int64_t t_ns, double* p, double* t) {
        return mh->TrueAnglesAt(c, t_ns, p, t);
      });
      // The cameras' trigger fires the drivers' latch input.
      s->SetStrobe([mh](int64_t k, int64_t t_ns, int64_t period_ns) { mh->Strobe(k, t_ns, period_ns); });
      heads = mh;
    }
    source = std::move(s);
    if (opt["tracking"].cast<bool>()) tracker = std::make_unique<HwTracker>(cameras, home, tracking);
  } else if (source_kind == "replay") {
    // Pre-render into memory (the heads hold their home pose), then replay.
    const int n = opt["replay_frames"].cast<int>();
    std::fprintf(stderr, "pre-rendering %d frames into memory...\n", n);
    studio::SimStudioSource render(std::move(sim_studio), std::move(motion), num_markers, false, n);
    std::vector<studio::MemoryReplaySource::Frame> frames;
    int w = 0, h = 0;
    studio::SourceFrame sf;
    while (render.Next(&sf)) {
      studio::MemoryReplaySource::Frame fr;
      fr.timestamp_ns = sf.timestamp_ns;
      fr.truth = sf.truth;
      fr.encoder.resize(sf.images.size());
      for (size_t c = 0; c < sf.images.size(); ++c) {
        const auto& im = sf.images[c];
        w = im.width;
        h = im.height;
        fr.images.push_back(std::make_shared<std::vector<uint8_t>>(im.data, im.data + size_t(w) * h));
        fr.encoder[c] = sf.encoder[c];
      }
      frames.push_back(std::move(fr));
    }
    auto s = std::make_unique<studio::MemoryReplaySource>(std::move(frames), w, h, rate, paced,
                                                          max_frames, opt["late_frame_ms"].cast<double>(),
                                                          faults);
    heads = s.get();
    source = std::move(s);
  } else {
    std::string why;
    if (source_kind == "genicam") {
#ifdef PTM_HAVE_GENICAM
      // The cameras' `genicam` blocks: the structs ptmocap.config loaded and checked.
      std::vector<camera::GenicamOptions> gen;
      for (const auto& g : spec["genicam"]) {
        camera::GenicamOptions o = g.cast<camera::GenicamOptions>();
        o.frame_rate_hz = o.trigger_source.empty() ? rate : 0.0;  // free running at the studio's rate
        gen.push_back(o);
      }
      source = studio::MakeGenicamSource(gen, rate, opt["late_frame_ms"].cast<double>(), max_frames, &why);
#else
      why = "this ptmocap-studio was built without GenICam support (PTM_WITH_GENICAM=OFF or no "
            "Aravis): install libaravis-dev and libusb-1.0-0-dev and rebuild";
#endif
    } else {
      source = studio::MakeV4l2Source(spec["args"]["devices"].cast<std::vector<std::string>>(), rate, &why);
    }
    if (!source) {
      std::fprintf(stderr, "ptmocap-studio: error: %s\n", why.c_str());
      return 1;
    }
    // The heads' real motor drivers, as the studio YAML wires them (hw::DriverOptions checked by
    // ptmocap.hw.driver_options); a camera without one (protocol none) is fixed at its home pose.
    std::vector<std::string> ids;
    std::vector<hw::RegisterMap> moving_maps;
    std::vector<Camera> moving_cameras;
    std::vector<studio::FixedPose> poses;
    const auto fixed = spec["fixed"].cast<std::vector<bool>>();
    for (size_t c = 0; c < cameras.size(); ++c) {
      poses.push_back({fixed[c], home[c].x(), home[c].y()});
      if (fixed[c]) continue;
      ids.push_back(cameras[c].id());
      moving_cameras.push_back(cameras[c]);
      moving_maps.push_back(register_maps[c]);
    }
    const auto drivers = spec["drivers"].cast<std::vector<hw::DriverOptions>>();
    if (!ids.empty()) {
      modbus = std::make_unique<studio::ModbusHeads>(ids, drivers, moving_maps, moving_cameras,
                                                     studio::ModbusHeadsOptions{});
      heads = modbus.get();
    }
    if (ids.size() < cameras.size()) {
      fixed_heads = std::make_unique<studio::FixedHeads>(poses, modbus.get());
      fixed_source = std::make_unique<studio::FixedPoseSource>(source.get(), poses);
      heads = fixed_heads.get();
    }
    if (opt["tracking"].cast<bool>() && !ids.empty()) tracker = std::make_unique<HwTracker>(cameras, home, tracking);
  }

  studio::StudioOptions so;
  so.extract_threads = opt["extract_threads"].cast<int>();
  so.queue_depth = opt["queue_depth"].cast<int>();
  so.every_frame = opt["every_frame"].cast<bool>();
  so.use_prior = opt["use_prior"].cast<bool>();
  so.slow_stage_us = opt["slow_stage_us"].cast<int64_t>();
  if (opt.contains("lockstep_frames")) so.lockstep_frames = opt["lockstep_frames"].cast<int>();
  if (opt.contains("on_record_error"))
    so.stop_on_record_error = opt["on_record_error"].cast<std::string>() != "continue";
  so.flush_every_frames = opt["flush_every_frames"].cast<int>();
  // The stages' options: the structs ptmocap.config loaded and checked (BindOptions), as they are.
  so.extract = spec["extract"].cast<ExtractOptions>();
  so.reconstruct = spec["reconstruct"].cast<ReconstructOptions>();
  so.label = spec["label"].cast<label::LabelerOptions>();
  // The skeleton ptmocap.studio_app built from the body model (the `skeleton` section), if any.
  if (spec.contains("skeleton") && !spec["skeleton"].is_none())
    so.skeleton = spec["skeleton"].cast<skeleton::Skeleton>();
  so.max_encoder_wait_ms = opt["encoder_wait_ms"].cast<double>();
  if (opt.contains("head_latch")) so.use_head_latch = opt["head_latch"].cast<bool>();
  if (spec.contains("take_path")) so.take_path = spec["take_path"].cast<std::string>();
  so.take_metadata_json = spec["metadata_json"].cast<std::string>();
  const std::string take_dir = spec["take_dir"].cast<std::string>();
  const std::string report_json = opt["report_json"].cast<std::string>();
  const double status_s = opt["status_interval_s"].cast<double>();
  const bool quiet = opt["quiet"].cast<bool>();

  std::unique_ptr<stream::Server> server;
  if (opt["stream"].cast<bool>()) {
    const stream::ServerOptions sopt = spec["stream"].cast<stream::ServerOptions>();
    server = std::make_unique<stream::Server>(sopt);
    std::string err;
    if (!server->Start(&err)) {
      std::fprintf(stderr, "ptmocap-studio: warning: the QTM RT stream is off: %s "
                   "(another studio running? use --stream-port 0 or --no-stream)\n", err.c_str());
      server.reset();
    } else {
      server->SetParameters(StreamParameters(model, cameras, rate, so.skeleton));
      std::fprintf(stderr, "ptmocap-studio: QTM RT stream on %s:%d (discovery UDP %d)\n",
                   sopt.bind_address.c_str(), server->command_port(), server->discovery_port());
    }
  }
  const int num_model_markers = model.num_markers();
  studio::Studio st(fixed_source ? fixed_source.get() : source.get(), heads, cameras, std::move(model), truth_to_model, so);
  if (tracker) st.SetTracker(tracker.get());
  if (server) {
    stream::Server* srv = server.get();
    st.SetFrameCallback([srv, num_model_markers](const studio::FrameRecord& r) {
      srv->Publish(StreamFrame(r, num_model_markers));
    });
    srv->SendEvent(stream::Event::kCaptureStarted);
  }
  // Injected driver faults (--fault-driver): each begins and ends at its time into the run.
  struct PendingFault {
    int camera;
    studio::DriverFault kind;
    std::string name;
    double start_s, duration_s;
    int phase = 0;  // 0 not begun, 1 on, 2 over
  };
  std::vector<PendingFault> driver_faults;
  if (spec.contains("driver_faults"))
    for (const auto& d : spec["driver_faults"]) {
      PendingFault pf{d["camera"].cast<int>(), studio::DriverFault::kSilent, d["kind"].cast<std::string>(),
                      d["start_s"].cast<double>(), d["duration_s"].cast<double>()};
      if (!studio::ParseDriverFault(pf.name, &pf.kind) || !modbus || !modbus->server(pf.camera)) {
        std::fprintf(stderr, "ptmocap-studio: error: --fault-driver %s: needs the simulated Modbus heads\n",
                     pf.name.c_str());
        return 2;
      }
      driver_faults.push_back(pf);
    }
  std::string why;
  {
    py::gil_scoped_release release;  // the realtime part holds no Python lock
    if (modbus) {
      modbus->Start();
      // Wait (bounded) until every head has answered, so the first frames have a known pose.
      for (int i = 0; i < 200; ++i) {
        bool all = true;
        for (int c = 0; c < modbus->num_heads(); ++c) all = all && modbus->State(c) == "ok";
        if (all) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    }
    if (!st.Start(&why)) {
      std::fprintf(stderr, "ptmocap-studio: error: %s\n", why.c_str());
      return 1;
    }
    const auto run_start = std::chrono::steady_clock::now();
    bool told_record_error = false;
    std::fprintf(stderr, "ptmocap-studio: %s, %s%s\n", source->Describe().c_str(),
                 seconds > 0 ? (std::to_string(seconds) + " s").c_str() : "until Ctrl-C",
                 so.take_path.empty() ? "" : (", recording " + so.take_path).c_str());
    const bool tty = ::isatty(2);
    auto next_status = std::chrono::steady_clock::now() + std::chrono::duration<double>(status_s);
    while (true) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      for (const auto& m : source->TakeMessages()) std::fprintf(stderr, "%sptmocap-studio: %s\n", tty ? "\n" : "", m.c_str());
      if (g_signal) {
        std::fprintf(stderr, "%sptmocap-studio: signal %d: stopping capture, draining, flushing the take\n",
                     tty ? "\n" : "", g_signal.load());
        st.RequestStop();
        break;
      }
      if (st.finished()) break;
      const double run_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - run_start).count();
      for (auto& pf : driver_faults) {
        const bool begin = pf.phase == 0 && run_s >= pf.start_s;
        const bool end = pf.phase == 1 && run_s >= pf.start_s + pf.duration_s;
        if (!begin && !end) continue;
        std::string err;
        if (!modbus->InjectFault(pf.camera, pf.kind, begin, pf.duration_s * 1e3, &err))
          std::fprintf(stderr, "%sptmocap-studio: warning: fault %s: %s\n", tty ? "\n" : "", pf.name.c_str(),
                       err.c_str());
        std::fprintf(stderr, "%sptmocap-studio: fault injected: %s driver %s %s at %.2f s\n", tty ? "\n" : "",
                     cameras[pf.camera].id().c_str(), pf.name.c_str(), begin ? "begins" : "ends", run_s);
        pf.phase = begin ? 1 : 2;
      }
      if (!told_record_error && st.recording_failed()) {
        // Loud at once, whatever --quiet says; the status line repeats it from now on.
        told_record_error = true;
        std::fprintf(stderr, "%sptmocap-studio: error: %s\n", tty ? "\n" : "", st.recording_error().c_str());
      }
      if (std::chrono::steady_clock::now() >= next_status) {
        next_status += std::chrono::duration<double>(status_s);
        const auto snap = st.Status();
        if (!quiet) PrintStatus(snap, tty);
      }
    }
    st.Wait();
    if (server) {
      server->SendEvent(stream::Event::kCaptureStopped);
      const auto ss = server->Stats();
      std::fprintf(stderr, "%sptmocap-studio: stream: %llu frames sent, %llu dropped for slow clients, "
                   "%llu clients\n", ::isatty(2) ? "\n" : "", (unsigned long long)ss.frames_sent,
                   (unsigned long long)ss.frames_dropped, (unsigned long long)ss.clients_accepted);
      server->Stop();
    }
    if (heads) heads->Shutdown();
    if (!quiet && ::isatty(2)) std::fprintf(stderr, "\n");
  }
  const std::string report = st.Report();
  std::fputs(report.c_str(), stdout);
  std::fflush(stdout);
  if (!st.recording_error().empty()) std::fprintf(stderr, "ptmocap-studio: error: %s\n", st.recording_error().c_str());
  if (!take_dir.empty()) {
    const std::string path = take_dir + "/report.txt";
    {
      std::ofstream rt(path);
      rt << report;
      rt.flush();
      if (!rt) {
        rt.close();
        ::unlink(path.c_str());  // no half-written report: it is on stdout
        std::fprintf(stderr, "ptmocap-studio: error: %s could not be written (%s); the report is on "
                     "stdout only\n", path.c_str(), std::strerror(errno));
      }
    }
    std::printf("take: %s (%lld frames)\n", take_dir.c_str(), (long long)st.recorded());
  }
  if (!report_json.empty()) {
    const auto& a = st.accuracy();
    const auto& l = st.latency();
    std::ofstream js(report_json);
    js << "{\"processed\":" << st.processed() << ",\"dropped_input\":" << st.dropped_input()
       << ",\"recorded\":" << st.recorded() << ",\"compute_p50_us\":" << l.compute.PercentileNs(0.5) / 1e3
       << ",\"compute_p99_us\":" << l.compute.PercentileNs(0.99) / 1e3
       << ",\"head_angles_p50_us\":" << l.head_angles.PercentileNs(0.5) / 1e3
       << ",\"reconstruct_p50_us\":" << l.reconstruct.PercentileNs(0.5) / 1e3
       << ",\"label_p50_us\":" << l.label.PercentileNs(0.5) / 1e3
       << ",\"skeleton_p50_us\":" << l.skeleton.PercentileNs(0.5) / 1e3
       << ",\"marker_frames\":" << a.marker_frames << ",\"reconstructed\":" << a.reconstructed
       << ",\"marker_frames_2views_all\":" << a.marker_frames_2views_all
       << ",\"marker_frames_2views\":" << a.marker_frames_2views  // cameras in use
       << ",\"reconstructed_2views\":" << a.reconstructed_2views
       << ",\"marker_frames_3views\":" << a.marker_frames_3views
       << ",\"reconstructed_3views\":" << a.reconstructed_3views
       << ",\"rms_error_mm\":" << (a.reconstructed ? std::sqrt(a.sum_sq_error_mm2 / a.reconstructed) : 0)
       << ",\"points\":" << a.points << ",\"ghost_points\":" << a.ghost_points
       << ",\"labeled_correct\":" << a.labeled_correct << ",\"labeled_wrong\":" << a.labeled_wrong
       << ",\"unlabeled_matched\":" << a.unlabeled_matched << ",\"findable\":" << a.findable
       << ",\"findable_correct\":" << a.findable_correct
       << ",\"recording_failed\":" << (st.recording_failed() ? "true" : "false") << ",\"heads\":[";
    const auto hc = st.head_counters();
    for (size_t c = 0; c < hc.size(); ++c)
      js << (c ? "," : "") << "{\"id\":" << studio::JsonQuote(cameras[c].id()) << ",\"late\":" << hc[c].late
         << ",\"no_image\":" << hc[c].no_image << ",\"pose_unknown\":" << hc[c].pose_unknown
         << ",\"waits\":" << hc[c].waits << ",\"wait_timeouts\":" << hc[c].wait_timeouts
         << ",\"not_waited_unresponsive\":" << hc[c].not_waited_unresponsive
         << ",\"not_waited_missed\":" << hc[c].not_waited_missed << ",\"wide_gap\":" << hc[c].wide_gap
         << ",\"held_past_newest\":" << hc[c].held_past_newest << "}";
    js << "]}\n";
  }
  return st.errors().empty() ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  // numpy (set-up only: configuration, model fit) must not start BLAS worker threads: idle,
  // they spin, and on a small machine they steal the realtime threads' cores. A user's own
  // setting wins.
  for (const char* var : {"OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"}) ::setenv(var, "1", 0);
  // Run the interpreter of the environment this binary was installed into (its bin/python), so
  // that the ptmocap package and its dependencies are found.
  PyConfig config;
  PyConfig_InitPythonConfig(&config);
  config.install_signal_handlers = 0;
  const std::string python = ExeDir() + "/python";
  if (::access(python.c_str(), X_OK) == 0) PyConfig_SetBytesString(&config, &config.program_name, python.c_str());
  config.parse_argv = 0;
  int code = 0;
  try {
    py::scoped_interpreter guard(&config, argc, const_cast<const char* const*>(argv), false);
    // Every Python error is turned into a message while the interpreter is alive: a
    // py::error_already_set that outlived `guard` would release its references after
    // finalisation (a crash instead of an error message).
    try {
      py::dict spec;
      try {
        py::list args;
        for (int i = 1; i < argc; ++i) args.append(argv[i]);
        spec = py::module_::import("ptmocap.studio_app").attr("prepare")(args);
      } catch (py::error_already_set& e) {
        if (e.matches(PyExc_SystemExit)) {
          const py::object c = e.value().attr("code");
          return c.is_none() ? 0 : (py::isinstance<py::int_>(c) ? c.cast<int>() : 2);
        }
        if (e.matches(PyExc_ImportError)) {
          std::fprintf(stderr,
                       "ptmocap-studio: error: cannot import the ptmocap package (%s). Run the copy installed in "
                       "the project's environment (bash tools/run.sh, or .venv/bin/ptmocap-studio), or put the "
                       "package on PYTHONPATH.\n",
                       e.what());
          return 2;
        }
        std::string msg;
        try {
          msg = py::module_::import("ptmocap.studio_app").attr("format_error")(e.value()).cast<std::string>();
        } catch (py::error_already_set& inner) {
          msg = e.what();
        }
        std::fprintf(stderr, "ptmocap-studio: error: %s\n", msg.c_str());
        return 2;
      }
      code = Run(spec);
    } catch (py::error_already_set& e) {
      std::fprintf(stderr, "ptmocap-studio: error: %s\n", e.what());
      return 1;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ptmocap-studio: error: %s\n", e.what());
    return 1;
  }
  return code;
}
