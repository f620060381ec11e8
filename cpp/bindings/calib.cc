// Bindings of ptm/calib: pan-tilt calibration (all-at-once, sequential baseline, joint
// refinement). Observations cross as numpy arrays; the solves release the GIL.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <functional>
#include <stdexcept>

#include "common.h"
#include "ptm/calib/pan_tilt_calibration.h"
#include "ptm/calib/sweep_simulator.h"
#include "ptm/calib/wand_calibration.h"
#include "ptm/calib/wand_simulator.h"

namespace py = pybind11;

namespace ptm::bindings {

namespace {

using VecX = Eigen::VectorXd;
using VecXi = Eigen::Matrix<int64_t, Eigen::Dynamic, 1>;

// (ok, why) of a Check() or IsValid() for Python: .def("check", OkWhy(&Options::Check)).
template <typename T>
auto OkWhy(bool (T::*check)(std::string*) const) {
  return [check](const T& t) {
    std::string why;
    const bool ok = (t.*check)(&why);
    return py::make_tuple(ok, why);
  };
}

std::vector<PanTiltObservation> ToObservations(const VecX& pan, const VecX& tilt,
                                               const VecXi& marker_ids, const PointsX2& pixels,
                                               const std::optional<VecXi>& timestamps_ns) {
  const Eigen::Index n = pan.size();
  auto bad = [&](const char* name, Eigen::Index got) {
    throw std::invalid_argument(std::string("observations: ") + name + " has " +
                                std::to_string(got) + " rows, pan has " + std::to_string(n));
  };
  if (tilt.size() != n) bad("tilt", tilt.size());
  if (marker_ids.size() != n) bad("marker_ids", marker_ids.size());
  if (pixels.rows() != n) bad("pixels", pixels.rows());
  if (timestamps_ns && timestamps_ns->size() != n) bad("timestamps_ns", timestamps_ns->size());
  std::vector<PanTiltObservation> out(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    out[i].pan_rad = pan[i];
    out[i].tilt_rad = tilt[i];
    out[i].marker_id = static_cast<int>(marker_ids[i]);
    out[i].pixel = pixels.row(i).transpose();
    out[i].timestamp_ns = timestamps_ns ? (*timestamps_ns)[i] : 0;
  }
  return out;
}

py::dict ObservationsToDict(const std::vector<PanTiltObservation>& obs) {
  const Eigen::Index n = static_cast<Eigen::Index>(obs.size());
  VecX pan(n), tilt(n);
  VecXi ids(n), ts(n);
  PointsX2 px(n, 2);
  for (Eigen::Index i = 0; i < n; ++i) {
    pan[i] = obs[i].pan_rad;
    tilt[i] = obs[i].tilt_rad;
    ids[i] = obs[i].marker_id;
    ts[i] = obs[i].timestamp_ns;
    px.row(i) = obs[i].pixel.transpose();
  }
  py::dict d;
  d["pan"] = pan;
  d["tilt"] = tilt;
  d["marker_ids"] = ids;
  d["pixels"] = px;
  d["timestamps_ns"] = ts;
  return d;
}


// Sightings from flat arrays: frame (N,), camera (N,), pixels (N * K, 2) in wand order.
std::vector<WandSighting> ToSightings(const VecXi& frames, const VecXi& cameras,
                                      const PointsX2& pixels, int K) {
  const Eigen::Index n = frames.size();
  if (cameras.size() != n) {
    throw std::invalid_argument("wand sightings: cameras has " + std::to_string(cameras.size()) +
                                " rows, frames has " + std::to_string(n));
  }
  if (pixels.rows() != n * K) {
    throw std::invalid_argument("wand sightings: pixels has " + std::to_string(pixels.rows()) +
                                " rows, expected frames x markers = " + std::to_string(n * K));
  }
  std::vector<WandSighting> out(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    out[i].frame = static_cast<int>(frames[i]);
    out[i].camera = static_cast<int>(cameras[i]);
    out[i].pixels = pixels.block(i * K, 0, K, 2);
  }
  return out;
}

WandModel MakeWand(const std::vector<double>& offsets) {
  WandModel w{offsets};
  std::string why;
  if (!w.IsValid(&why)) throw std::invalid_argument(why);
  return w;
}

// The fields both wand summaries have (fixed cameras and pan-tilt heads); the caller adds its own.
template <typename S>
py::class_<S> BindWandSummary(py::module_& m, const char* name) {
  return py::class_<S>(m, name)
      .def_readonly("status", &S::status)
      .def_readonly("message", &S::message)
      .def_readonly("cameras", &S::cameras)
      .def_readonly("quality", &S::quality)
      .def_readonly("reference_camera", &S::reference_camera)
      .def_readonly("num_frames", &S::num_frames)
      .def_readonly("iterations", &S::iterations)
      .def_readonly("solve_time_s", &S::solve_time_s)
      .def_readonly("rms_px", &S::rms_px)
      .def_readonly("cost_per_iteration", &S::cost_per_iteration)
      .def_readonly("first_fine_iteration", &S::first_fine_iteration)
      .def_readonly("length_frames", &S::length_frames)
      .def_readonly("length_error_mm", &S::length_error_mm)
      .def_readonly("length_error_mean_mm", &S::length_error_mean_mm)
      .def_readonly("length_error_p95_mm", &S::length_error_p95_mm);
}

// options->progress calls `progress(stage, iteration, cost)` under the GIL (None: no progress).
void SetProgress(const py::object& progress, WandCalibrationOptions* options) {
  if (progress.is_none()) return;
  py::function f = progress;
  options->progress = [f](int stage, int iteration, double cost) {
    py::gil_scoped_acquire gil;
    try {
      f(stage, iteration, cost);
    } catch (const py::error_already_set&) {
      // A failing progress display must not abort the solve.
    }
  };
}

// The cameras (FixedCamera or pan-tilt Camera) re-expressed in the world given world_from_calib.
template <typename Cam>
std::vector<Cam> InWorldFrame(const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                              std::vector<Cam> cameras) {
  Rigidd w;
  w.R = R;
  w.t = t;
  ApplyWorldFrame(w, &cameras);
  return cameras;
}

void BindWandCalib(py::module_& m) {
  py::class_<WandModel>(m, "WandModel")
      .def(py::init(&MakeWand), py::arg("offsets_mm"),
           "Wand of 3 or 5 collinear markers at these offsets along it, mm (increasing from 0).")
      .def_readonly("offsets_mm", &WandModel::offsets_mm)
      .def_property_readonly("num_markers", &WandModel::num_markers)
      .def_property_readonly("length_mm", &WandModel::length_mm);

  py::class_<FixedCamera>(m, "FixedCamera")
      .def(py::init([](std::string id, const Intrinsics& intr, const Eigen::Matrix3d& R,
                       const Eigen::Vector3d& t) {
             FixedCamera c;
             c.id = std::move(id);
             c.intrinsics = intr;
             c.cam_from_world.R = R;
             c.cam_from_world.t = t;
             return c;
           }),
           py::arg("id"), py::arg("intrinsics"), py::arg("rotation") = Eigen::Matrix3d::Identity(),
           py::arg("translation") = Eigen::Vector3d::Zero(),
           "Fixed camera: intrinsics and cam_from_world (rotation 3x3, translation mm).")
      .def_readonly("id", &FixedCamera::id)
      .def_readonly("intrinsics", &FixedCamera::intrinsics)
      .def_property_readonly("rotation", [](const FixedCamera& c) { return Eigen::Matrix3d(c.cam_from_world.R); })
      .def_property_readonly("translation", [](const FixedCamera& c) { return Eigen::Vector3d(c.cam_from_world.t); })
      .def_property_readonly("center", &FixedCamera::Center)
      .def("to_camera", &FixedCamera::ToCamera,
           "ptm Camera with this pose at (pan, tilt) = (0, 0).");

#define PTM_RW(field) .def_readwrite(#field, &WandCalibrationOptions::field)
  py::class_<WandCalibrationOptions>(m, "WandCalibrationOptions")
      .def(py::init<>())
      PTM_RW(min_sightings) PTM_RW(min_shared_frames) PTM_RW(coarse_loss_scale_px)
      PTM_RW(loss_scale_px) PTM_RW(outlier_threshold_px) PTM_RW(max_outlier_fraction)
      PTM_RW(estimate_focal_and_center) PTM_RW(estimate_radial_distortion)
      PTM_RW(estimate_tangential_distortion) PTM_RW(max_num_iterations)
      PTM_RW(function_tolerance) PTM_RW(num_threads) PTM_RW(suspect_rms_factor)
      .def("check", OkWhy(&WandCalibrationOptions::Check));
#undef PTM_RW

  py::class_<WandCameraQuality>(m, "WandCameraQuality")
      .def_readonly("id", &WandCameraQuality::id)
      .def_readonly("num_sightings", &WandCameraQuality::num_sightings)
      .def_readonly("num_outliers", &WandCameraQuality::num_outliers)
      .def_readonly("rms_px", &WandCameraQuality::rms_px)
      .def_readonly("p95_px", &WandCameraQuality::p95_px)
      .def_readonly("initial_rms_px", &WandCameraQuality::initial_rms_px)
      .def_readonly("suspect", &WandCameraQuality::suspect)
      .def_readonly("why_suspect", &WandCameraQuality::why_suspect);

  using W = WandCalibrationSummary;
  BindWandSummary<W>(m, "WandCalibrationSummary")
      .def_readonly("init_time_s", &W::init_time_s)
      .def_readonly("wand_points", &W::wand_points)
      .def_readonly("wand_directions", &W::wand_directions)
      .def("is_valid", OkWhy(&W::IsValid));

  py::class_<FloorAlignment>(m, "FloorAlignment")
      .def_readonly("ok", &FloorAlignment::ok)
      .def_readonly("message", &FloorAlignment::message)
      .def_property_readonly("rotation", [](const FloorAlignment& a) { return Eigen::Matrix3d(a.world_from_calib.R); })
      .def_property_readonly("translation", [](const FloorAlignment& a) { return Eigen::Vector3d(a.world_from_calib.t); })
      .def_readonly("assignment", &FloorAlignment::assignment)
      .def_readonly("rms_mm", &FloorAlignment::rms_mm);

  py::class_<BumpCamera>(m, "BumpCamera")
      .def_readonly("id", &BumpCamera::id)
      .def_readonly("num_sightings", &BumpCamera::num_sightings)
      .def_readonly("rms_saved_px", &BumpCamera::rms_saved_px)
      .def_readonly("rms_refit_px", &BumpCamera::rms_refit_px)
      .def_readonly("displacement_px", &BumpCamera::displacement_px)
      .def_readonly("rotation_deg", &BumpCamera::rotation_deg)
      .def_readonly("translation_mm", &BumpCamera::translation_mm)
      .def_readonly("judged", &BumpCamera::judged)
      .def_readonly("moved", &BumpCamera::moved);

  py::class_<BumpSummary>(m, "BumpSummary")
      .def_readonly("status", &BumpSummary::status)
      .def_readonly("message", &BumpSummary::message)
      .def_readonly("cameras", &BumpSummary::cameras)
      .def_readonly("moved", &BumpSummary::moved);

  m.def(
      "detect_wand",
      [](const PointsX2& centroids, const WandModel& wand, double max_line_distance_px,
         double max_ratio_error, int max_centroids) -> std::optional<PointsX2> {
        WandDetectionOptions o;
        o.max_line_distance_px = max_line_distance_px;
        o.max_ratio_error = max_ratio_error;
        o.max_centroids = max_centroids;
        std::string why;
        if (!o.Check(&why)) throw std::invalid_argument("detect_wand: " + why);
        return DetectWand(centroids, wand, o);
      },
      py::arg("centroids"), py::arg("wand"), py::arg("max_line_distance_px") = 1.5,
      py::arg("max_ratio_error") = 0.04, py::arg("max_centroids") = 16,
      "The wand's centroids (K, 2) in offset order, or None (no wand / ambiguous).");
  m.def(
      "calibrate_wand",
      [](const std::vector<FixedCamera>& initial, const WandModel& wand, const VecXi& frames,
         const VecXi& cameras, const PointsX2& pixels, WandCalibrationOptions options,
         const py::object& progress) {
        const auto sightings = ToSightings(frames, cameras, pixels, wand.num_markers());
        SetProgress(progress, &options);
        py::gil_scoped_release release;
        return CalibrateWand(initial, wand, sightings, options);
      },
      py::arg("initial"), py::arg("wand"), py::arg("frames"), py::arg("cameras"),
      py::arg("pixels"), py::arg("options") = WandCalibrationOptions(),
      py::arg("progress") = py::none(),
      "Wand calibration of fixed cameras. Sightings: frames (N,), camera indices (N,), pixels "
      "(N * K, 2) in wand order; progress(stage, iteration, cost) is called per LM iteration.");
  m.def(
      "triangulate_static_markers",
      [](const std::vector<FixedCamera>& cameras, const std::vector<PointsX2>& centroids,
         double max_px, int min_views, double merge_mm) {
        return TriangulateStaticMarkers(cameras, centroids, max_px, min_views, merge_mm);
      },
      py::arg("cameras"), py::arg("centroids"), py::arg("max_px") = 2.0, py::arg("min_views") = 3,
      py::arg("merge_mm") = 5.0, "Static markers (P, 3) mm from per-camera unordered centroids.");
  m.def("align_floor_frame", &AlignFloorFrame, py::arg("model_in_world"), py::arg("measured"),
        py::arg("max_rms_mm") = 5.0,
        "Matches triangulated floor-frame markers to the model; world_from_calib as rotation, "
        "translation.");
  m.def("apply_world_frame", &InWorldFrame<FixedCamera>, py::arg("rotation"), py::arg("translation"),
        py::arg("cameras"),
        "The cameras re-expressed in the world given world_from_calib.");
  m.def(
      "check_bump",
      [](const std::vector<FixedCamera>& saved, const WandModel& wand, const VecXi& frames,
         const VecXi& cameras, const PointsX2& pixels, double max_displacement_px,
         int min_sightings) {
        BumpOptions o;
        o.max_displacement_px = max_displacement_px;
        o.min_sightings = min_sightings;
        const auto sightings = ToSightings(frames, cameras, pixels, wand.num_markers());
        py::gil_scoped_release release;
        return CheckBump(saved, wand, sightings, o);
      },
      py::arg("saved"), py::arg("wand"), py::arg("frames"), py::arg("cameras"), py::arg("pixels"),
      py::arg("max_displacement_px") = 0.2, py::arg("min_sightings") = 10,
      "Compares a new wave with the saved calibration; names the cameras that moved.");

  BindWandSummary<PanTiltWandSummary>(m, "PanTiltWandSummary");
  m.def(
      "calibrate_wand_pan_tilt",
      [](const std::vector<Camera>& initial, const WandModel& wand, const VecXi& frames,
         const VecXi& cameras, const PointsX2& pixels, const VecX& pan, const VecX& tilt,
         WandCalibrationOptions options, const py::object& progress) {
        auto sightings = ToSightings(frames, cameras, pixels, wand.num_markers());
        if (pan.size() != frames.size() || tilt.size() != frames.size()) {
          throw std::invalid_argument("wand sightings: pan / tilt have " +
                                      std::to_string(pan.size()) + " / " +
                                      std::to_string(tilt.size()) + " rows, frames has " +
                                      std::to_string(frames.size()));
        }
        for (size_t i = 0; i < sightings.size(); ++i) {
          sightings[i].pan_rad = pan[static_cast<Eigen::Index>(i)];
          sightings[i].tilt_rad = tilt[static_cast<Eigen::Index>(i)];
        }
        SetProgress(progress, &options);
        py::gil_scoped_release release;
        return CalibrateWandPanTilt(initial, wand, sightings, options);
      },
      py::arg("initial"), py::arg("wand"), py::arg("frames"), py::arg("cameras"),
      py::arg("pixels"), py::arg("pan"), py::arg("tilt"),
      py::arg("options") = WandCalibrationOptions(), py::arg("progress") = py::none(),
      "Wand calibration of pan-tilt cameras moving during the wave: intrinsics and DH heads, the "
      "encoder angles (pan, tilt) of each sighting entering the chain.");
  m.def("apply_world_frame_heads", &InWorldFrame<Camera>, py::arg("rotation"), py::arg("translation"),
        py::arg("cameras"),
        "The pan-tilt cameras with world_from_base <- world_from_calib * world_from_base.");
  m.def(
      "simulate_wand_scene",
      [](int num_cameras, int num_frames, double noise_px, uint64_t seed) {
        const WandScene s = MakeWandScene(num_cameras, num_frames, noise_px, seed);
        py::dict d;
        d["truth"] = s.truth;
        d["initial"] = s.initial;
        d["wand"] = s.wand;
        VecXi f(s.sightings.size()), c(s.sightings.size());
        const int K = s.wand.num_markers();
        PointsX2 px(static_cast<Eigen::Index>(s.sightings.size()) * K, 2);
        for (size_t i = 0; i < s.sightings.size(); ++i) {
          f[i] = s.sightings[i].frame;
          c[i] = s.sightings[i].camera;
          px.block(static_cast<Eigen::Index>(i) * K, 0, K, 2) = s.sightings[i].pixels;
        }
        d["frames"] = f;
        d["cameras"] = c;
        d["pixels"] = px;
        d["floor_model"] = s.floor_model;
        d["floor_centroids"] = s.floor_centroids;
        return d;
      },
      py::arg("num_cameras") = 4, py::arg("num_frames") = 300, py::arg("noise_px") = 0.1,
      py::arg("seed") = 1, "Test helper: the C++ tests' synthetic wand scene (projections only).");
}

}  // namespace

void BindCalib(py::module_& m) {
  py::enum_<CalibStatus>(m, "CalibStatus")
      .value("SUCCESS", CalibStatus::kSuccess)
      .value("INVALID_INPUT", CalibStatus::kInvalidInput)
      .value("TOO_FEW_OBSERVATIONS", CalibStatus::kTooFewObservations)
      .value("UNOBSERVABLE", CalibStatus::kUnobservable)
      .value("TOO_MANY_OUTLIERS", CalibStatus::kTooManyOutliers)
      .value("NOT_CONVERGED", CalibStatus::kNotConverged);

  py::enum_<RobustLoss>(m, "RobustLoss")
      .value("NONE", RobustLoss::kNone)
      .value("HUBER", RobustLoss::kHuber)
      .value("CAUCHY", RobustLoss::kCauchy);

  py::class_<CalibrationFrame>(m, "CalibrationFrame")
      .def(py::init([](const VecXi& ids, const PointsX3& points) {
             CalibrationFrame f;
             f.marker_ids.assign(ids.data(), ids.data() + ids.size());
             f.points_in_world = points;
             std::string why;
             if (!f.IsValid(&why)) throw std::invalid_argument("CalibrationFrame: " + why);
             return f;
           }),
           py::arg("marker_ids"), py::arg("points_in_world"))
      .def_property_readonly("marker_ids",
                             [](const CalibrationFrame& f) { return f.marker_ids; })
      .def_readonly("points_in_world", &CalibrationFrame::points_in_world)
      .def_property_readonly("num_markers", &CalibrationFrame::num_markers)
      .def("index_of", &CalibrationFrame::IndexOf, py::arg("marker_id"));

#define PTM_RW(field) .def_readwrite(#field, &PanTiltCalibrationOptions::field)
  py::class_<PanTiltCalibrationOptions>(m, "PanTiltCalibrationOptions")
      .def(py::init<>())
      PTM_RW(robust_loss) PTM_RW(loss_scale_px) PTM_RW(coarse_loss_scale_px)
      PTM_RW(outlier_threshold_px) PTM_RW(max_outlier_fraction) PTM_RW(min_observations)
      PTM_RW(min_orientations) PTM_RW(min_markers) PTM_RW(min_joint_span_rad)
      PTM_RW(estimate_radial_distortion) PTM_RW(estimate_tangential_distortion)
      PTM_RW(max_num_iterations) PTM_RW(function_tolerance) PTM_RW(parameter_tolerance)
      PTM_RW(gradient_tolerance) PTM_RW(compute_covariance) PTM_RW(min_relative_singular_value)
      PTM_RW(max_sigma_rad) PTM_RW(max_sigma_mm) PTM_RW(max_sigma_alpha_px)
      PTM_RW(max_alpha_change_fraction) PTM_RW(num_threads) PTM_RW(share_orientation_poses)
      .def("check", OkWhy(&PanTiltCalibrationOptions::Check));
#undef PTM_RW

  py::class_<JointCalibrationOptions>(m, "JointCalibrationOptions")
      .def(py::init<>())
      .def_readwrite("camera", &JointCalibrationOptions::camera)
      .def_readwrite("marker_prior_sigma_mm", &JointCalibrationOptions::marker_prior_sigma_mm);

  py::class_<ParameterEstimate>(m, "ParameterEstimate")
      .def_readonly("name", &ParameterEstimate::name)
      .def_readonly("unit", &ParameterEstimate::unit)
      .def_readonly("value", &ParameterEstimate::value)
      .def_readonly("sigma", &ParameterEstimate::sigma)
      .def_readonly("fixed", &ParameterEstimate::fixed)
      .def_readonly("note", &ParameterEstimate::note)
      .def("__repr__", [](const ParameterEstimate& p) {
        return "ParameterEstimate(" + p.name + "=" + std::to_string(p.value) + " +- " +
               std::to_string(p.sigma) + " " + p.unit + ")";
      });

  using S = PanTiltCalibrationSummary;
  py::class_<S>(m, "PanTiltCalibrationSummary")
      .def_readonly("status", &S::status)
      .def_readonly("message", &S::message)
      .def_readonly("camera_id", &S::camera_id)
      .def_readonly("intrinsics", &S::intrinsics)
      .def_readonly("head", &S::head)
      .def_readonly("parameters", &S::parameters)
      .def_readonly("covariance", &S::covariance)
      .def_readonly("unobservable", &S::unobservable)
      .def_readonly("warnings", &S::warnings)
      .def_readonly("num_observations", &S::num_observations)
      .def_readonly("num_orientations", &S::num_orientations)
      .def_readonly("num_markers", &S::num_markers)
      .def_readonly("num_inliers", &S::num_inliers)
      .def_readonly("iterations", &S::iterations)
      .def_readonly("solve_time_s", &S::solve_time_s)
      .def_readonly("initial_rms_px", &S::initial_rms_px)
      .def_readonly("rms_px", &S::rms_px)
      .def_readonly("max_residual_px", &S::max_residual_px)
      .def_readonly("sigma0_px", &S::sigma0_px)
      .def_readonly("cost_per_iteration", &S::cost_per_iteration)
      .def_readonly("rms_per_iteration_px", &S::rms_per_iteration_px)
      .def_readonly("first_fine_iteration", &S::first_fine_iteration)
      .def_readonly("residuals_px", &S::residuals_px)
      .def_property_readonly("inlier",
                             [](const S& s) {
                               Eigen::Matrix<bool, Eigen::Dynamic, 1> v(s.inlier.size());
                               for (size_t i = 0; i < s.inlier.size(); ++i) v[i] = s.inlier[i];
                               return v;
                             })
      .def("is_valid", OkWhy(&S::IsValid))
      .def("to_camera", &S::ToCamera);

  using J = JointCalibrationSummary;
  py::class_<J>(m, "JointCalibrationSummary")
      .def_readonly("status", &J::status)
      .def_readonly("message", &J::message)
      .def_readonly("cameras", &J::cameras)
      .def_readonly("refined_frame", &J::refined_frame)
      .def_readonly("marker_shift_mm", &J::marker_shift_mm)
      .def_readonly("iterations", &J::iterations)
      .def_readonly("solve_time_s", &J::solve_time_s)
      .def_readonly("rms_px", &J::rms_px)
      .def("is_valid", OkWhy(&J::IsValid));

  auto single = [](bool sequential) {
    return [sequential](const Camera& initial, const CalibrationFrame& frame, const VecX& pan,
                        const VecX& tilt, const VecXi& marker_ids, const PointsX2& pixels,
                        const std::optional<VecXi>& timestamps_ns,
                        const PanTiltCalibrationOptions& options) {
      const auto obs = ToObservations(pan, tilt, marker_ids, pixels, timestamps_ns);
      py::gil_scoped_release release;
      return sequential ? CalibratePanTiltSequential(initial, frame, obs, options)
                        : CalibratePanTilt(initial, frame, obs, options);
    };
  };
  m.def("calibrate_pan_tilt", single(false), py::arg("initial"), py::arg("frame"), py::arg("pan"),
        py::arg("tilt"), py::arg("marker_ids"), py::arg("pixels"),
        py::arg("timestamps_ns") = py::none(),
        py::arg("options") = PanTiltCalibrationOptions(),
        "All-at-once calibration of one pan-tilt camera from observations of a calibration frame "
        "(angles rad, pixels (N, 2)); returns a PanTiltCalibrationSummary (check .status).");
  m.def("calibrate_pan_tilt_sequential", single(true), py::arg("initial"), py::arg("frame"),
        py::arg("pan"), py::arg("tilt"), py::arg("marker_ids"), py::arg("pixels"),
        py::arg("timestamps_ns") = py::none(),
        py::arg("options") = PanTiltCalibrationOptions(),
        "The sequential baseline (pan axis, then tilt axis, then camera).");
  m.def(
      "calibrate_joint",
      [](const std::vector<Camera>& initial, const CalibrationFrame& frame,
         const std::vector<py::dict>& observations, const JointCalibrationOptions& options) {
        std::vector<std::vector<PanTiltObservation>> obs;
        for (const py::dict& d : observations) {
          std::optional<VecXi> ts;
          if (d.contains("timestamps_ns")) ts = d["timestamps_ns"].cast<VecXi>();
          obs.push_back(ToObservations(d["pan"].cast<VecX>(), d["tilt"].cast<VecX>(),
                                       d["marker_ids"].cast<VecXi>(),
                                       d["pixels"].cast<PointsX2>(), ts));
        }
        py::gil_scoped_release release;
        return CalibrateJoint(initial, frame, obs, options);
      },
      py::arg("initial"), py::arg("frame"), py::arg("observations"),
      py::arg("options") = JointCalibrationOptions(),
      "Joint refinement of all cameras (+ marker positions); observations: one dict per camera "
      "with keys pan, tilt, marker_ids, pixels[, timestamps_ns].");
  m.def("canonical_head", &CanonicalHead, py::arg("head"),
        "The equivalent head in the calibration gauge (pan link identity, tilt theta_offset = d "
        "= 0).");
  m.def("camera_param_names", [] {
    const auto& n = CameraParamNames();
    return std::vector<std::string>(n.begin(), n.end());
  });
  m.def("head_gauge_fixed_indices", &HeadGaugeFixedIndices);
  m.def("pointing_error_mm", &PointingErrorMm, py::arg("estimate"), py::arg("truth"),
        py::arg("pan"), py::arg("tilt"), py::arg("distance_mm") = 4000.0,
        "Lateral miss (mm) at distance_mm of the model's optical axis (ray through its principal "
        "point) from the true ray through the same pixel, both at (pan, tilt).");
  m.def("optical_axis_error_mm", &OpticalAxisErrorMm, py::arg("estimate"), py::arg("truth"),
        py::arg("pan"), py::arg("tilt"), py::arg("distance_mm") = 4000.0,
        "Lateral miss (mm) at distance_mm between the two cameras' z axes.");
  m.def("centre_error_mm", &CentreErrorMm, py::arg("estimate"), py::arg("truth"), py::arg("pan"),
        py::arg("tilt"), "Distance between the optical centres at (pan, tilt) (mm).");
  m.def(
      "simulate_pan_tilt_sweep",
      [](const Camera& nominal, const Camera& truth, const CalibrationFrame& frame,
         int num_orientations, double offset_fraction_of_fov, double noise_px,
         double mis_association_fraction, uint64_t seed) {
        SweepOptions o;
        o.num_orientations = num_orientations;
        o.offset_fraction_of_fov = offset_fraction_of_fov;
        o.noise_px = noise_px;
        o.mis_association_fraction = mis_association_fraction;
        return ObservationsToDict(SimulateSweep(nominal, truth, frame, o, seed));
      },
      py::arg("nominal"), py::arg("truth"), py::arg("frame"), py::arg("num_orientations") = 50,
      py::arg("offset_fraction_of_fov") = 0.3, py::arg("noise_px") = 0.1,
      py::arg("mis_association_fraction") = 0.0, py::arg("seed") = 1,
      "Test helper: random sweep around the frame (the C++ tests' simulator).");
  BindWandCalib(m);
}

}  // namespace ptm::bindings
