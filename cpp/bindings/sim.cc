// Bindings of ptm/sim: motor axes, the renderer and the simulated studio (SimStudio). Types are
// converted to numpy; RenderFrame runs without the GIL.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "common.h"
#include "options.h"
#include "ptm/sim/motor.h"
#include "ptm/sim/random.h"
#include "ptm/sim/render.h"
#include "ptm/sim/scene.h"
#include "ptm/sim/studio.h"

namespace py = pybind11;

namespace ptm::bindings {

namespace {

using namespace ptm::sim;

// Frame output owned by Python: images, truth and the encoder log of one RenderFrame call.
struct PyFrame {
  std::vector<uint8_t> images;
  FrameTruth truth;
  std::vector<EncoderSample> encoder_log;
  int width = 0, height = 0;
};

template <typename T>
py::array_t<T> Empty(std::vector<py::ssize_t> shape) {
  return py::array_t<T>(shape);
}

py::array_t<uint8_t> Images(std::shared_ptr<PyFrame> f) {
  const py::ssize_t nc = static_cast<py::ssize_t>(f->truth.cameras.size());
  // The array keeps the frame alive; no copy of the pixels.
  auto* keep = new std::shared_ptr<PyFrame>(f);
  py::capsule owner(keep, [](void* p) { delete static_cast<std::shared_ptr<PyFrame>*>(p); });
  return py::array_t<uint8_t>(
      {nc, static_cast<py::ssize_t>(f->height), static_cast<py::ssize_t>(f->width)},
      f->images.data(), owner);
}

}  // namespace

void BindSim(py::module_& m) {
  // Files speak milliseconds, percent and degrees (the studio YAML's convention); the struct SI.
  constexpr double kDegPerRad = 180.0 / 3.14159265358979323846;
  BindOptions<MotorAxisOptions>(m, "MotorAxisOptions", "One direct-drive axis: plant, PID spec, limits, encoder",
                                CheckWhy<MotorAxisOptions>)
      .field("inertia_kgm2", &MotorAxisOptions::inertia_kgm2, "rotor + load inertia about the axis, kg m^2")
      .field("damping_nms", &MotorAxisOptions::damping_nms, "viscous friction, N m s / rad")
      .field("load_torque_nm", &MotorAxisOptions::load_torque_nm, "constant load torque (tilt imbalance), N m")
      .field("max_torque_nm", &MotorAxisOptions::max_torque_nm, "drive peak torque; the command saturates here, N m")
      .field("control_rate_hz", &MotorAxisOptions::control_rate_hz, "PID loop rate, Hz (>= 1000)")
      .scaled("rise_time_ms", "rise_time_s", &MotorAxisOptions::rise_time_s, 1e3,
              "closed-loop 10-90 % rise time of a small step, ms")
      .scaled("overshoot_pct", "overshoot", &MotorAxisOptions::overshoot, 1e2,
              "closed-loop overshoot of a small step, %")
      .scaled("integral_time_ms", "integral_time_s", &MotorAxisOptions::integral_time_s, 1e3,
              "PID integral time Ti, ms (0 = no integral action)")
      .scaled("max_velocity_deg_s", "max_velocity_rad_s", &MotorAxisOptions::max_velocity_rad_s, kDegPerRad,
              "reference velocity limit, deg/s (0 = none)")
      .scaled("max_acceleration_deg_s2", "max_acceleration_rad_s2", &MotorAxisOptions::max_acceleration_rad_s2,
              kDegPerRad, "reference acceleration limit, deg/s^2 (0 = none)")
      .field("counts_per_rev", &MotorAxisOptions::counts_per_rev, "encoder counts per revolution")
      .scaled("min_angle_deg", "min_angle_rad", &MotorAxisOptions::min_angle_rad, kDegPerRad,
              "soft limit: targets clamp at this, deg (the studio: also at the head's joint limit)")
      .scaled("max_angle_deg", "max_angle_rad", &MotorAxisOptions::max_angle_rad, kDegPerRad,
              "soft limit: targets clamp at this, deg (the studio: also at the head's joint limit)");

  py::class_<PidGains>(m, "PidGains")
      .def_readonly("kp", &PidGains::kp)
      .def_readonly("ki", &PidGains::ki)
      .def_readonly("kd", &PidGains::kd)
      .def_readonly("zeta", &PidGains::zeta)
      .def_readonly("omega_n", &PidGains::omega_n);

  py::class_<EncoderReading>(m, "EncoderReading")
      .def_readonly("timestamp_ns", &EncoderReading::timestamp_ns)
      .def_readonly("counts", &EncoderReading::counts)
      .def_readonly("angle_rad", &EncoderReading::angle_rad)
      .def("__repr__", [](const EncoderReading& r) {
        return "EncoderReading(timestamp_ns=" + std::to_string(r.timestamp_ns) +
               ", counts=" + std::to_string(r.counts) +
               ", angle_rad=" + std::to_string(r.angle_rad) + ")";
      });

  py::class_<MotorAxis>(m, "MotorAxis",
                        "Direct-drive axis with a PID position loop (transport-free)")
      .def(py::init<const MotorAxisOptions&, double>(), py::arg("options"),
           py::arg("angle_rad") = 0.0)
      .def("reset", &MotorAxis::Reset, py::arg("angle_rad"), py::arg("timestamp_ns") = 0)
      .def("set_target", &MotorAxis::SetTarget, py::arg("angle_rad"))
      .def("set_load_torque", &MotorAxis::SetLoadTorque, py::arg("load_torque_nm"))
      .def("step", &MotorAxis::Step, py::arg("dt_s"))
      .def("advance_to", &MotorAxis::AdvanceTo, py::arg("timestamp_ns"))
      .def("read_encoder", &MotorAxis::ReadEncoder)
      .def_property_readonly("angle_rad", &MotorAxis::angle_rad)
      .def_property_readonly("velocity_rad_s", &MotorAxis::velocity_rad_s)
      .def_property_readonly("target_rad", &MotorAxis::target_rad)
      .def_property_readonly("reference_rad", &MotorAxis::reference_rad)
      .def_property_readonly("torque_nm", &MotorAxis::torque_nm)
      .def_property_readonly("timestamp_ns", &MotorAxis::timestamp_ns)
      .def_property_readonly("gains", &MotorAxis::gains)
      .def_property_readonly("options", &MotorAxis::options);

  py::class_<PanTiltUnit>(m, "PanTiltUnit", "The pan and tilt axes of one head")
      .def(py::init<const MotorAxisOptions&, const MotorAxisOptions&, double, double>(),
           py::arg("pan"), py::arg("tilt"), py::arg("pan_rad") = 0.0, py::arg("tilt_rad") = 0.0)
      .def("reset", &PanTiltUnit::Reset, py::arg("pan_rad"), py::arg("tilt_rad"),
           py::arg("timestamp_ns") = 0)
      .def("set_target", &PanTiltUnit::SetTarget, py::arg("pan_rad"), py::arg("tilt_rad"))
      .def("step", &PanTiltUnit::Step, py::arg("dt_s"))
      .def("advance_to", &PanTiltUnit::AdvanceTo, py::arg("timestamp_ns"))
      .def("read_encoders",
           [](const PanTiltUnit& u) {
             const PanTiltReading r = u.ReadEncoders();
             return py::make_tuple(r.pan, r.tilt);
           })
      .def_property_readonly("pan", py::overload_cast<>(&PanTiltUnit::pan, py::const_),
                             py::return_value_policy::reference_internal)
      .def_property_readonly("tilt", py::overload_cast<>(&PanTiltUnit::tilt, py::const_),
                             py::return_value_policy::reference_internal);

  BindOptions<RenderOptions>(m, "RenderOptions", "Sensor model of the renderer", CheckWhy<RenderOptions>)
      .field("background_dn", &RenderOptions::background_dn, "mean dark level of the sensor, DN")
      .field("read_noise_dn", &RenderOptions::read_noise_dn, "Gaussian read noise sigma, DN")
      .field("edge_width_px", &RenderOptions::edge_width_px, "soft-edge ramp width of a disk, px (0 = hard)")
      .field("edge_steps", &RenderOptions::edge_steps, "nested exact disks making the ramp (>= 1)")
      .field("motion_blur_samples", &RenderOptions::motion_blur_samples, "exposure path samples (1 = no blur)")
      .field("hot_pixel_fraction", &RenderOptions::hot_pixel_fraction, "fraction of stuck-bright pixels")
      .field("hot_pixel_dn", &RenderOptions::hot_pixel_dn, "level of a hot pixel, DN");

  BindOptions<FixedGhost>(m, "FixedGhost", "A ghost reflection at a fixed image position", NoCheck<FixedGhost>)
      .field("camera", &FixedGhost::camera, "camera index, -1 = every camera")
      .field("u", &FixedGhost::u, "column, px")
      .field("v", &FixedGhost::v, "row, px")
      .field("radius_px", &FixedGhost::radius_px, "radius, px")
      .field("peak_dn", &FixedGhost::peak_dn, "peak above dark, DN")
      .cls()
      .def(py::init([](int camera, double u, double v, double radius_px, double peak_dn) {
             return FixedGhost{camera, u, v, radius_px, peak_dn};
           }),
           py::arg("camera"), py::arg("u") = 0.0, py::arg("v") = 0.0, py::arg("radius_px") = 2.0,
           py::arg("peak_dn") = 150.0);

  py::class_<Capsule>(m, "Capsule", "Body capsule whose ends are means of marker indices")
      .def(py::init([](std::vector<int> a, std::vector<int> b, double r) {
             return Capsule{a, b, r};
           }),
           py::arg("end_a"), py::arg("end_b"), py::arg("radius_mm"))
      .def_readwrite("end_a", &Capsule::end_a)
      .def_readwrite("end_b", &Capsule::end_b)
      .def_readwrite("radius_mm", &Capsule::radius_mm);

  BindOptions<SimStudioOptions>(m, "SimStudioOptions", "The simulated studio's images and encoders",
                                CheckWhy<SimStudioOptions>)
      .field("frame_rate_hz", &SimStudioOptions::frame_rate_hz, "genlocked frame rate, Hz")
      .field("exposure_us", &SimStudioOptions::exposure_us, "exposure time, us (motion blur)")
      .field("marker_diameter_mm", &SimStudioOptions::marker_diameter_mm, "marker sphere diameter, mm")
      .field("peak_dn_at_reference", &SimStudioOptions::peak_dn_at_reference,
             "marker peak above dark at reference_distance_mm, DN; falls as 1/d^2")
      .field("reference_distance_mm", &SimStudioOptions::reference_distance_mm, "see peak_dn_at_reference, mm")
      .field("near_mm", &SimStudioOptions::near_mm, "nearest in-view distance along the optical axis, mm")
      .field("marker_occlusion", &SimStudioOptions::marker_occlusion, "hide markers behind nearer markers")
      .field("encoder_rate_hz", &SimStudioOptions::encoder_rate_hz, "encoder log rate per head, Hz (0 = none)")
      .field("random_ghosts_per_frame", &SimStudioOptions::random_ghosts_per_frame,
             "mean random ghosts per camera per frame (Poisson)")
      .field("ghost_radius_px", &SimStudioOptions::ghost_radius_px, "random ghost radius (x U[0.5, 1.5]), px")
      .field("ghost_peak_dn", &SimStudioOptions::ghost_peak_dn, "random ghost peak (x U[0.5, 1.5]), DN")
      .list("fixed_ghosts", &SimStudioOptions::fixed_ghosts, "ghosts at fixed image positions")
      .nested("render", &SimStudioOptions::render, "renderer settings")
      .field("seed", &SimStudioOptions::seed, "seed of every random stream");

  m.attr("SIM_FLAG_MISSING") = static_cast<int>(kMissing);
  m.attr("SIM_FLAG_IN_FRONT") = static_cast<int>(kInFront);
  m.attr("SIM_FLAG_IN_VIEW") = static_cast<int>(kInView);
  m.attr("SIM_FLAG_OCCLUDED_BY_BODY") = static_cast<int>(kOccludedByBody);
  m.attr("SIM_FLAG_OCCLUDED_BY_MARKER") = static_cast<int>(kOccludedByMarker);
  m.attr("SIM_FLAG_DRAWN") = static_cast<int>(kDrawn);

  py::class_<PyFrame, std::shared_ptr<PyFrame>>(m, "SimFrameData",
                                                "Raw output of SimStudio.render_frame")
      .def_property_readonly("frame_index", [](const PyFrame& f) { return f.truth.frame_index; })
      .def_property_readonly("timestamp_ns", [](const PyFrame& f) { return f.truth.timestamp_ns; })
      .def_property_readonly(
          "images", [](std::shared_ptr<PyFrame> f) { return Images(f); },
          "(C, H, W) uint8 images (a view kept alive by the array)")
      .def_property_readonly("points", [](const PyFrame& f) { return f.truth.points; })
      .def_property_readonly("pixels",
                             [](const PyFrame& f) {
                               const py::ssize_t nc = f.truth.cameras.size(),
                                                 nm = f.truth.points.rows();
                               auto a = Empty<double>({nc, nm, 2});
                               auto r = a.mutable_unchecked<3>();
                               for (py::ssize_t c = 0; c < nc; ++c)
                                 for (py::ssize_t i = 0; i < nm; ++i)
                                   for (int k = 0; k < 2; ++k)
                                     r(c, i, k) = f.truth.cameras[c].pixels(i, k);
                               return a;
                             })
      .def_property_readonly("radius_px",
                             [](const PyFrame& f) {
                               const py::ssize_t nc = f.truth.cameras.size(),
                                                 nm = f.truth.points.rows();
                               auto a = Empty<double>({nc, nm});
                               auto r = a.mutable_unchecked<2>();
                               for (py::ssize_t c = 0; c < nc; ++c)
                                 for (py::ssize_t i = 0; i < nm; ++i)
                                   r(c, i) = f.truth.cameras[c].radius_px[i];
                               return a;
                             })
      .def_property_readonly("flags",
                             [](const PyFrame& f) {
                               const py::ssize_t nc = f.truth.cameras.size(),
                                                 nm = f.truth.points.rows();
                               auto a = Empty<uint8_t>({nc, nm});
                               auto r = a.mutable_unchecked<2>();
                               for (py::ssize_t c = 0; c < nc; ++c)
                                 for (py::ssize_t i = 0; i < nm; ++i)
                                   r(c, i) = f.truth.cameras[c].flags[i];
                               return a;
                             })
      .def_property_readonly("pan_tilt",
                             [](const PyFrame& f) {
                               const py::ssize_t nc = f.truth.cameras.size();
                               auto a = Empty<double>({nc, 2});
                               auto r = a.mutable_unchecked<2>();
                               for (py::ssize_t c = 0; c < nc; ++c) {
                                 r(c, 0) = f.truth.cameras[c].pan_rad;
                                 r(c, 1) = f.truth.cameras[c].tilt_rad;
                               }
                               return a;
                             })
      .def_property_readonly(
          "encoder_counts",
          [](const PyFrame& f) {
            const py::ssize_t nc = f.truth.cameras.size();
            auto a = Empty<int64_t>({nc, 2});
            auto r = a.mutable_unchecked<2>();
            for (py::ssize_t c = 0; c < nc; ++c) {
              r(c, 0) = f.truth.cameras[c].pan_encoder.counts;
              r(c, 1) = f.truth.cameras[c].tilt_encoder.counts;
            }
            return a;
          },
          "(C, 2) int64 pan/tilt encoder counts latched at the frame time")
      .def_property_readonly("encoder_angles",
                             [](const PyFrame& f) {
                               const py::ssize_t nc = f.truth.cameras.size();
                               auto a = Empty<double>({nc, 2});
                               auto r = a.mutable_unchecked<2>();
                               for (py::ssize_t c = 0; c < nc; ++c) {
                                 r(c, 0) = f.truth.cameras[c].pan_encoder.angle_rad;
                                 r(c, 1) = f.truth.cameras[c].tilt_encoder.angle_rad;
                               }
                               return a;
                             })
      .def_property_readonly("cam_from_world_rotation",
                             [](const PyFrame& f) {
                               const py::ssize_t nc = f.truth.cameras.size();
                               auto a = Empty<double>({nc, 3, 3});
                               auto r = a.mutable_unchecked<3>();
                               for (py::ssize_t c = 0; c < nc; ++c)
                                 for (int i = 0; i < 3; ++i)
                                   for (int j = 0; j < 3; ++j)
                                     r(c, i, j) = f.truth.cameras[c].cam_from_world.R(i, j);
                               return a;
                             })
      .def_property_readonly("cam_from_world_translation",
                             [](const PyFrame& f) {
                               const py::ssize_t nc = f.truth.cameras.size();
                               auto a = Empty<double>({nc, 3});
                               auto r = a.mutable_unchecked<2>();
                               for (py::ssize_t c = 0; c < nc; ++c)
                                 for (int i = 0; i < 3; ++i)
                                   r(c, i) = f.truth.cameras[c].cam_from_world.t(i);
                               return a;
                             })
      .def_property_readonly(
          "ghosts",
          [](const PyFrame& f) {
            py::list out;
            for (const CameraTruth& ct : f.truth.cameras) {
              auto a = Empty<double>({static_cast<py::ssize_t>(ct.ghosts.size()), 4});
              auto r = a.mutable_unchecked<2>();
              for (size_t g = 0; g < ct.ghosts.size(); ++g) {
                r(g, 0) = ct.ghosts[g].u0;
                r(g, 1) = ct.ghosts[g].v0;
                r(g, 2) = ct.ghosts[g].radius_px;
                r(g, 3) = ct.ghosts[g].peak_dn;
              }
              out.append(a);
            }
            return out;
          },
          "per camera a (K, 4) array [u, v, radius_px, peak_dn] of the ghosts drawn")
      .def_property_readonly(
          "encoder_log",
          [](const PyFrame& f) {
            const py::ssize_t n = f.encoder_log.size();
            auto cam = Empty<int32_t>({n});
            auto ts = Empty<int64_t>({n});
            auto counts = Empty<int64_t>({n, 2});
            auto angles = Empty<double>({n, 2});
            auto c = cam.mutable_unchecked<1>();
            auto t = ts.mutable_unchecked<1>();
            auto k = counts.mutable_unchecked<2>();
            auto a = angles.mutable_unchecked<2>();
            for (py::ssize_t i = 0; i < n; ++i) {
              const EncoderSample& s = f.encoder_log[i];
              c(i) = s.camera;
              t(i) = s.timestamp_ns;
              k(i, 0) = s.pan_counts;
              k(i, 1) = s.tilt_counts;
              a(i, 0) = s.pan_rad;
              a(i, 1) = s.tilt_rad;
            }
            return py::make_tuple(cam, ts, counts, angles);
          },
          "(camera (N,) int32, timestamp_ns (N,) int64, counts (N, 2) int64, angles (N, 2) rad)");

  py::class_<SimStudio>(m, "SimStudio", "Genlocked pan-tilt cameras, motors and renderer")
      .def(py::init(
               [](std::vector<Camera> cameras,
                  std::vector<std::pair<MotorAxisOptions, MotorAxisOptions>> motors,
                  const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>>&
                      home,
                  const SimStudioOptions& options, std::vector<Capsule> capsules) {
                 std::vector<MotorPair> mp;
                 for (auto& p : motors) mp.push_back({p.first, p.second});
                 std::vector<Eigen::Vector2d> h;
                 for (Eigen::Index i = 0; i < home.rows(); ++i)
                   h.emplace_back(home(i, 0), home(i, 1));
                 return SimStudio(std::move(cameras), std::move(mp), std::move(h), options,
                                  std::move(capsules));
               }),
           py::arg("cameras"), py::arg("motors"), py::arg("home"), py::arg("options"),
           py::arg("capsules") = std::vector<Capsule>{})
      .def_property_readonly("num_cameras", &SimStudio::num_cameras)
      .def("camera", &SimStudio::camera, py::arg("index"))
      .def("unit", &SimStudio::unit, py::arg("index"), py::return_value_policy::reference_internal)
      .def("frame_timestamp_ns", &SimStudio::FrameTimestampNs, py::arg("frame_index"))
      .def_property_readonly("now_ns", &SimStudio::now_ns)
      .def(
          "hot_pixels",
          [](const SimStudio& s, int c) {
            const auto& hp = s.hot_pixels(c);
            const int w = s.camera(c).intrinsics().width;
            auto a = py::array_t<int32_t>({static_cast<py::ssize_t>(hp.size()), py::ssize_t{2}});
            auto r = a.mutable_unchecked<2>();
            for (size_t i = 0; i < hp.size(); ++i) {
              r(i, 0) = hp[i] % w;
              r(i, 1) = hp[i] / w;
            }
            return a;
          },
          py::arg("camera"), "(K, 2) int32 [u, v] of the camera's hot pixels")
      .def("set_target", &SimStudio::SetTarget, py::arg("camera"), py::arg("pan_rad"),
           py::arg("tilt_rad"))
      .def(
          "render_frame",
          [](SimStudio& s, int64_t k, const PointsX3& points, std::optional<PointsX3> open,
             std::optional<PointsX3> close) {
            auto f = std::make_shared<PyFrame>();
            const Intrinsics& in0 = s.camera(0).intrinsics();
            for (int c = 1; c < s.num_cameras(); ++c) {
              const Intrinsics& in = s.camera(c).intrinsics();
              if (in.width != in0.width || in.height != in0.height)
                throw std::invalid_argument("SimStudio.render_frame: camera " + s.camera(c).id() +
                                            " image size differs from camera " + s.camera(0).id());
            }
            f->width = in0.width;
            f->height = in0.height;
            {
              py::gil_scoped_release release;
              s.RenderFrame(k, points, open ? &*open : nullptr, close ? &*close : nullptr,
                            &f->images, &f->truth, &f->encoder_log);
            }
            return f;
          },
          py::arg("frame_index"), py::arg("points"), py::arg("points_open") = py::none(),
          py::arg("points_close") = py::none(),
          "Advances the motors to t_k and renders frame k of (M, 3) world points (NaN = missing)");

  py::class_<PolyhedraSceneOptions>(m, "PolyhedraSceneOptions")
      .def(py::init<>())
      .def_readwrite("num_bodies", &PolyhedraSceneOptions::num_bodies)
      .def_readwrite("min_markers_per_body", &PolyhedraSceneOptions::min_markers_per_body)
      .def_readwrite("max_markers_per_body", &PolyhedraSceneOptions::max_markers_per_body)
      .def_readwrite("num_distractors", &PolyhedraSceneOptions::num_distractors)
      .def_readwrite("volume_min_mm", &PolyhedraSceneOptions::volume_min_mm)
      .def_readwrite("volume_max_mm", &PolyhedraSceneOptions::volume_max_mm)
      .def_readwrite("size_mm", &PolyhedraSceneOptions::size_mm)
      .def_readwrite("min_separation_mm", &PolyhedraSceneOptions::min_separation_mm)
      .def_readwrite("min_distance_gap_mm", &PolyhedraSceneOptions::min_distance_gap_mm)
      .def_readwrite("min_frequency_hz", &PolyhedraSceneOptions::min_frequency_hz)
      .def_readwrite("max_frequency_hz", &PolyhedraSceneOptions::max_frequency_hz)
      .def_readwrite("max_angle_rad", &PolyhedraSceneOptions::max_angle_rad)
      .def_readwrite("num_harmonics", &PolyhedraSceneOptions::num_harmonics)
      .def_readwrite("seed", &PolyhedraSceneOptions::seed);

  py::class_<PolyhedraScene>(m, "PolyhedraScene",
                             "Random rigid polyhedra + distractors, smooth motion")
      .def(py::init<const PolyhedraSceneOptions&, std::vector<PointsX3>>(), py::arg("options"),
           py::arg("shapes") = std::vector<PointsX3>{})
      .def_property_readonly("num_bodies", &PolyhedraScene::num_bodies)
      .def_property_readonly("num_markers", &PolyhedraScene::num_markers)
      .def_property_readonly("labels", &PolyhedraScene::labels)
      .def_property_readonly("body_of_marker", &PolyhedraScene::body_of_marker)
      .def_property_readonly("shapes", &PolyhedraScene::shapes)
      .def(
          "positions",
          [](const PolyhedraScene& s, const Eigen::Ref<const Eigen::VectorXd>& times) {
            const py::ssize_t nt = times.size(), nm = s.num_markers();
            py::array_t<double> out({nt, nm, py::ssize_t{3}});
            auto r = out.mutable_unchecked<3>();
            PointsX3 p;
            for (py::ssize_t i = 0; i < nt; ++i) {
              s.Positions(times[i], &p);
              for (py::ssize_t j = 0; j < nm; ++j)
                for (int k = 0; k < 3; ++k) r(i, j, k) = p(j, k);
            }
            return out;
          },
          py::arg("times_s"), "(T,) s -> (T, M, 3) mm")
      .def(
          "world_from_body",
          [](const PolyhedraScene& s, int body, const Eigen::Ref<const Eigen::VectorXd>& times) {
            if (body < 0 || body >= s.num_bodies())
              throw std::invalid_argument("PolyhedraScene.world_from_body: body " +
                                          std::to_string(body) + " out of range [0, " +
                                          std::to_string(s.num_bodies()) + ")");
            const py::ssize_t nt = times.size();
            py::array_t<double> R({nt, py::ssize_t{3}, py::ssize_t{3}});
            py::array_t<double> t({nt, py::ssize_t{3}});
            auto rr = R.mutable_unchecked<3>();
            auto tt = t.mutable_unchecked<2>();
            for (py::ssize_t i = 0; i < nt; ++i) {
              const Rigidd w = s.WorldFromBody(body, times[i]);
              for (int a = 0; a < 3; ++a) {
                tt(i, a) = w.t[a];
                for (int b = 0; b < 3; ++b) rr(i, a, b) = w.R(a, b);
              }
            }
            return py::make_tuple(R, t);
          },
          py::arg("body"), py::arg("times_s"), "(R (T, 3, 3), t (T, 3)): world_from_body");

  m.def(
      "random_polyhedron",
      [](uint64_t seed, int n, double size_mm, double min_separation_mm, double min_distance_gap_mm,
         int max_tries) {
        Xorshift64Star rng(seed);
        auto p =
            RandomPolyhedron(rng, n, size_mm, min_separation_mm, min_distance_gap_mm, max_tries);
        if (!p)
          throw std::invalid_argument("random_polyhedron: no asymmetric " + std::to_string(n) +
                                      "-marker polyhedron of size " + std::to_string(size_mm) +
                                      " mm found in " + std::to_string(max_tries) + " tries");
        return *p;
      },
      py::arg("seed"), py::arg("num_markers"), py::arg("size_mm") = 200.0,
      py::arg("min_separation_mm") = 40.0, py::arg("min_distance_gap_mm") = 6.0,
      py::arg("max_tries") = 10000);

  m.def(
      "render_disks",
      [](int width, int height,
         const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 7, Eigen::RowMajor>>& disks,
         const RenderOptions& options, uint64_t noise_seed, uint64_t camera_seed) {
        std::vector<Disk> d(disks.rows());
        for (Eigen::Index i = 0; i < disks.rows(); ++i)
          d[i] = Disk{disks(i, 0), disks(i, 1), disks(i, 2), disks(i, 3),
                      disks(i, 4), disks(i, 5), disks(i, 6)};
        py::array_t<uint8_t> img({height, width});
        ImageRenderer r(width, height, options, camera_seed);
        r.Render(d, noise_seed, img.mutable_data());
        return img;
      },
      py::arg("width"), py::arg("height"), py::arg("disks"), py::arg("options"),
      py::arg("noise_seed") = 1, py::arg("camera_seed") = 1,
      "Renders (N, 7) disks [u0 v0 u1 v1 radius_px peak_dn depth_mm] into an (H, W) uint8 image");
  m.def("circle_rect_area", &CircleRectArea, py::arg("r"), py::arg("x0"), py::arg("x1"),
        py::arg("y0"), py::arg("y1"));
}

}  // namespace ptm::bindings
