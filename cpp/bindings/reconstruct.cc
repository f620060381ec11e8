// Bindings of ptm/reconstruct: EncoderTrack, ReconstructOptions, Reconstructor. A frame is given
// as a list of per-camera tuples (camera_index, pan_rad, tilt_rad, centroids (N, 2)[, flags (N)]);
// results come back as numpy arrays.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <stdexcept>

#include "common.h"
#include "options.h"
#include "ptm/reconstruct/encoder.h"
#include "ptm/reconstruct/reconstruct.h"

namespace py = pybind11;

namespace ptm::bindings {

namespace {

FrameInput ToFrame(int64_t frame_index, int64_t timestamp_ns, const py::list& cameras) {
  FrameInput f;
  f.frame_index = frame_index;
  f.timestamp_ns = timestamp_ns;
  for (size_t s = 0; s < cameras.size(); ++s) {
    const py::tuple t = cameras[s].cast<py::tuple>();
    if (t.size() < 4 || t.size() > 5) {
      throw std::invalid_argument("frame " + std::to_string(frame_index) + ", entry " +
                                  std::to_string(s) +
                                  ": expected (camera, pan_rad, tilt_rad, centroids[, flags])");
    }
    CameraFrame cf;
    cf.camera = t[0].cast<int>();
    cf.pan_rad = t[1].is_none() ? NAN : t[1].cast<double>();
    cf.tilt_rad = t[2].is_none() ? NAN : t[2].cast<double>();
    py::array_t<double, py::array::c_style | py::array::forcecast> c(t[3]);
    if (c.size() == 0) {
      cf.centroids_px.resize(0, 2);
    } else {
      if (c.ndim() != 2 || c.shape(1) != 2) {
        throw std::invalid_argument("frame " + std::to_string(frame_index) + ", camera index " +
                                    std::to_string(cf.camera) +
                                    ": centroids must be (N, 2) pixels");
      }
      cf.centroids_px = Eigen::Map<const PointsX2>(c.data(), c.shape(0), 2);
    }
    if (t.size() == 5 && !t[4].is_none()) {
      py::array_t<uint32_t, py::array::c_style | py::array::forcecast> fl(t[4]);
      cf.centroid_flags.assign(fl.data(), fl.data() + fl.size());
    }
    f.cameras.push_back(std::move(cf));
  }
  return f;
}

py::dict ResultDict(const FrameResult& r) {
  const py::ssize_t n = static_cast<py::ssize_t>(r.points.size());
  PointsX3 pos(n, 3);
  py::array_t<double> rms_px(n), rms_mm(n), quality(n);
  py::array_t<uint32_t> flags(n);
  py::array_t<int32_t> num_views(n);
  auto a = rms_px.mutable_unchecked<1>(), b = rms_mm.mutable_unchecked<1>(),
       q = quality.mutable_unchecked<1>();
  auto fl = flags.mutable_unchecked<1>();
  auto nv = num_views.mutable_unchecked<1>();
  const py::ssize_t k = static_cast<py::ssize_t>(r.observations.size());
  py::array_t<int32_t> obs({k, py::ssize_t(3)});
  py::array_t<double> obs_res(k);
  auto mo = obs.mutable_unchecked<2>();
  auto mr = obs_res.mutable_unchecked<1>();
  for (py::ssize_t i = 0; i < n; ++i) {
    const ReconstructedPoint& p = r.points[i];
    pos.row(i) = p.position_mm.transpose();
    a(i) = p.rms_residual_px;
    b(i) = p.rms_residual_mm;
    q(i) = p.quality;
    fl(i) = p.flags;
    nv(i) = p.num_observations;
    for (int j = 0; j < p.num_observations; ++j) {
      const Observation& o = r.observations[p.first_observation + j];
      const py::ssize_t row = p.first_observation + j;
      mo(row, 0) = static_cast<int32_t>(i);
      mo(row, 1) = o.camera;
      mo(row, 2) = o.centroid;
      mr(row) = o.residual_px;
    }
  }
  py::list cams;
  for (const CameraStatus& c : r.cameras) {
    py::dict d;
    d["camera"] = c.camera;
    d["used"] = c.used;
    d["num_centroids"] = c.num_centroids;
    d["num_invalid_centroids"] = c.num_invalid_centroids;
    d["flags"] = c.flags;
    cams.append(d);
  }
  py::dict d;
  d["frame_index"] = r.frame_index;
  d["flags"] = r.flags;
  d["messages"] = r.messages;
  d["positions_mm"] = pos;
  d["rms_residual_px"] = rms_px;
  d["rms_residual_mm"] = rms_mm;
  d["quality"] = quality;
  d["point_flags"] = flags;
  d["num_views"] = num_views;
  d["observations"] = obs;           // (K, 3): point, camera, centroid
  d["observation_residual_px"] = obs_res;
  d["cameras"] = cams;
  d["num_candidate_pairs"] = r.num_candidate_pairs;
  d["num_rejected_ghosts"] = r.num_rejected_ghosts;
  d["num_rejected_residual"] = r.num_rejected_residual;
  return d;
}

}  // namespace

void BindReconstruct(py::module_& m) {
  py::enum_<AngleStatus>(m, "AngleStatus")
      .value("OK", AngleStatus::kOk)
      .value("NO_SAMPLES", AngleStatus::kNoSamples)
      .value("BEFORE_SAMPLES", AngleStatus::kBeforeSamples)
      .value("AFTER_SAMPLES", AngleStatus::kAfterSamples)
      .value("GAP", AngleStatus::kGap)
      .value("NOT_FINITE", AngleStatus::kNotFinite);

  py::class_<EncoderTrack>(m, "EncoderTrack")
      .def(py::init([](const Eigen::Ref<const Eigen::Matrix<int64_t, Eigen::Dynamic, 1>>& t_ns,
                       const Eigen::Ref<const Eigen::VectorXd>& pan,
                       const Eigen::Ref<const Eigen::VectorXd>& tilt) {
             if (t_ns.size() != pan.size() || t_ns.size() != tilt.size())
               throw std::invalid_argument("EncoderTrack: timestamps_ns, pan and tilt differ in length");
             std::vector<EncoderSample> s(t_ns.size());
             for (Eigen::Index i = 0; i < t_ns.size(); ++i) s[i] = {t_ns[i], pan[i], tilt[i]};
             return EncoderTrack(std::move(s));
           }),
           py::arg("timestamps_ns"), py::arg("pan_rad"), py::arg("tilt_rad"))
      .def("__len__", [](const EncoderTrack& t) { return t.samples().size(); })
      .def(
          "at",
          [](const EncoderTrack& t, int64_t t_ns, int64_t max_gap_ns, int64_t max_extrapolation_ns) {
            const HeadAngles a = t.At(t_ns, max_gap_ns, max_extrapolation_ns);
            return py::make_tuple(a.status, a.pan_rad, a.tilt_rad);
          },
          py::arg("t_ns"), py::arg("max_gap_ns") = 20'000'000,
          py::arg("max_extrapolation_ns") = 2'000'000,
          "(status, pan_rad, tilt_rad) at time t_ns (linear interpolation).");
  m.def("angle_status_name", [](AngleStatus s) { return std::string(AngleStatusName(s)); });

  BindOptions<ReconstructOptions>(m, "ReconstructOptions", "Reconstruction: ray pairing gates, triangulation",
                                  CheckWhy<ReconstructOptions>)
      .field("gate_mm", &ReconstructOptions::gate_mm, "two rays pair when their lines pass within this, mm")
      .field("min_depth_mm", &ReconstructOptions::min_depth_mm, "least distance in front of each camera, mm")
      .field("max_depth_mm", &ReconstructOptions::max_depth_mm, "largest distance in front of each camera, mm")
      .field("min_ray_angle_rad", &ReconstructOptions::min_ray_angle_rad,
             "rays closer in direction than this cannot triangulate, rad")
      .field("max_residual_px", &ReconstructOptions::max_residual_px,
             "views with a larger reprojection residual after refinement are dropped, px")
      .field("expected_residual_px", &ReconstructOptions::expected_residual_px,
             "typical residual of a good point (quality score scale), px")
      .field("visibility_margin_px", &ReconstructOptions::visibility_margin_px,
             "ghost check: a camera is an unexplained view if the point projects this far inside it, px ...")
      .field("consistency_px", &ReconstructOptions::consistency_px, "... and none of its centroids is this close, px")
      .field("max_unexplained_views", &ReconstructOptions::max_unexplained_views,
             "2-view points with more unexplained views are rejected as ghosts")
      .field("min_views", &ReconstructOptions::min_views, "least number of cameras for a point")
      .field("merged_weight", &ReconstructOptions::merged_weight, "triangulation weight of merged centroids")
      .field("max_iterations", &ReconstructOptions::max_iterations, "Gauss-Newton iterations");

  m.attr("FRAME_FEWER_THAN_TWO_CAMERAS") = static_cast<uint32_t>(kFrameFewerThanTwoCameras);
  m.attr("FRAME_UNKNOWN_CAMERA") = static_cast<uint32_t>(kFrameUnknownCamera);
  m.attr("FRAME_UNKNOWN_POSE") = static_cast<uint32_t>(kFrameUnknownPose);
  m.attr("FRAME_ANGLES_OUT_OF_RANGE") = static_cast<uint32_t>(kFrameAnglesOutOfRange);
  m.attr("FRAME_INVALID_CENTROIDS") = static_cast<uint32_t>(kFrameInvalidCentroids);
  m.attr("FRAME_BAD_FLAGS_SIZE") = static_cast<uint32_t>(kFrameBadFlagsSize);
  m.attr("POINT_TWO_VIEWS") = static_cast<uint32_t>(kPointTwoViews);
  m.attr("POINT_FROM_MERGED") = static_cast<uint32_t>(kPointFromMerged);

  py::class_<Reconstructor>(m, "Reconstructor")
      .def(py::init<std::vector<Camera>, ReconstructOptions>(), py::arg("cameras"),
           py::arg("options") = ReconstructOptions{})
      .def_property_readonly("num_cameras", &Reconstructor::num_cameras)
      .def_property_readonly("options", &Reconstructor::options)
      .def(
          "reconstruct",
          [](Reconstructor& rec, int64_t frame_index, int64_t timestamp_ns, const py::list& cams) {
            const FrameInput f = ToFrame(frame_index, timestamp_ns, cams);
            FrameResult r;
            {
              py::gil_scoped_release release;
              rec.Reconstruct(f, &r);
            }
            return ResultDict(r);
          },
          py::arg("frame_index"), py::arg("timestamp_ns"), py::arg("cameras"),
          "cameras: list of (camera_index, pan_rad, tilt_rad, centroids (N, 2)[, flags (N)]).")
      .def(
          "triangulate_known",
          [](Reconstructor& rec, int64_t frame_index, int64_t timestamp_ns, const py::list& cams,
             const std::vector<std::vector<std::pair<int, int>>>& tracks) {
            const FrameInput f = ToFrame(frame_index, timestamp_ns, cams);
            FrameResult r;
            {
              py::gil_scoped_release release;
              rec.TriangulateKnown(f, tracks, &r);
            }
            return ResultDict(r);
          },
          py::arg("frame_index"), py::arg("timestamp_ns"), py::arg("cameras"), py::arg("tracks"),
          "Oracle: triangulate given correspondences; tracks[i] = [(entry, centroid), ...]. "
          "Row i of the result is track i (NaN if < 2 valid views).");
}

}  // namespace ptm::bindings
