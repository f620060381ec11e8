// Bindings of ptm/calib: pan-tilt calibration (all-at-once, sequential baseline, joint
// refinement). Observations cross as numpy arrays; the solves release the GIL.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <stdexcept>

#include "common.h"
#include "ptm/calib/pan_tilt_calibration.h"
#include "ptm/calib/sweep_simulator.h"

namespace py = pybind11;

namespace ptm::bindings {

namespace {

using VecX = Eigen::VectorXd;
using VecXi = Eigen::Matrix<int64_t, Eigen::Dynamic, 1>;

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
      .def("check", [](const PanTiltCalibrationOptions& o) {
        std::string why;
        const bool ok = o.Check(&why);
        return py::make_tuple(ok, why);
      });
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
      .def("is_valid",
           [](const S& s) {
             std::string why;
             const bool ok = s.IsValid(&why);
             return py::make_tuple(ok, why);
           })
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
      .def("is_valid", [](const J& s) {
        std::string why;
        const bool ok = s.IsValid(&why);
        return py::make_tuple(ok, why);
      });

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
}

}  // namespace ptm::bindings
