// Bindings of ptm/geometry: Intrinsics, DhLink, JointLimits, PanTiltHead, Camera, AimAt.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "common.h"
#include "ptm/geometry/camera.h"

namespace py = pybind11;

namespace ptm::bindings {

namespace {
py::tuple RigidToTuple(const Rigidd& r) {
  return py::make_tuple(Eigen::Matrix3d(r.R), Eigen::Vector3d(r.t));
}
}  // namespace

void BindGeometry(py::module_& m) {
  py::class_<Intrinsics>(m, "Intrinsics")
      .def(py::init<>())
      .def_readwrite("alpha", &Intrinsics::alpha)
      .def_readwrite("cx", &Intrinsics::cx)
      .def_readwrite("cy", &Intrinsics::cy)
      .def_readwrite("k1", &Intrinsics::k1)
      .def_readwrite("k2", &Intrinsics::k2)
      .def_readwrite("p1", &Intrinsics::p1)
      .def_readwrite("p2", &Intrinsics::p2)
      .def_readwrite("width", &Intrinsics::width)
      .def_readwrite("height", &Intrinsics::height)
      .def("to_params", [](const Intrinsics& in) {
        const auto p = in.ToParams();
        return Eigen::Matrix<double, 7, 1>(p.data());
      })
      .def_static("from_params",
                  [](const Eigen::Matrix<double, 7, 1>& p, int w, int h) {
                    return Intrinsics::FromParams(p.data(), w, h);
                  })
      .def("is_valid",
           [](const Intrinsics& in) {
             std::string why;
             const bool ok = in.IsValid(&why);
             return py::make_tuple(ok, why);
           })
      .def("horizontal_fov_rad", &Intrinsics::HorizontalFovRad)
      .def("project",
           [](const Intrinsics& in, const Eigen::Ref<const PointsX3>& pts) {
             PointsX2 out(pts.rows(), 2);
             for (Eigen::Index i = 0; i < pts.rows(); ++i) {
               Eigen::Vector2d px;
               if (!Project(in, pts.row(i).transpose(), &px)) px.setConstant(NAN);
               out.row(i) = px.transpose();
             }
             return out;
           },
           py::arg("points_in_cam"), "(N, 3) camera-frame points (mm) -> (N, 2) pixels (NaN behind)")
      .def("unproject",
           [](const Intrinsics& in, const Eigen::Ref<const PointsX2>& px) {
             PointsX3 out(px.rows(), 3);
             for (Eigen::Index i = 0; i < px.rows(); ++i) {
               Eigen::Vector3d ray;
               if (!Unproject(in, px.row(i).transpose(), &ray)) ray.setConstant(NAN);
               out.row(i) = ray.transpose();
             }
             return out;
           },
           py::arg("pixels"), "(N, 2) pixels -> (N, 3) unit rays in the camera frame")
      .def("__repr__", [](const Intrinsics& in) {
        return "Intrinsics(alpha=" + std::to_string(in.alpha) + ", cx=" + std::to_string(in.cx) +
               ", cy=" + std::to_string(in.cy) + ", " + std::to_string(in.width) + "x" +
               std::to_string(in.height) + ")";
      });

  py::class_<DhLink>(m, "DhLink")
      .def(py::init<>())
      .def(py::init([](double theta_offset, double alpha, double d, double a) {
             return DhLink{theta_offset, alpha, d, a};
           }),
           py::arg("theta_offset") = 0.0, py::arg("alpha") = 0.0, py::arg("d") = 0.0,
           py::arg("a") = 0.0)
      .def_readwrite("theta_offset", &DhLink::theta_offset)
      .def_readwrite("alpha", &DhLink::alpha)
      .def_readwrite("d", &DhLink::d)
      .def_readwrite("a", &DhLink::a);

  py::class_<JointLimits>(m, "JointLimits")
      .def(py::init([](double lo, double hi) { return JointLimits{lo, hi}; }), py::arg("min"),
           py::arg("max"))
      .def_readwrite("min", &JointLimits::min)
      .def_readwrite("max", &JointLimits::max)
      .def("contains", &JointLimits::Contains);

  py::class_<AimResult>(m, "AimResult")
      .def_readonly("ok", &AimResult::ok)
      .def_readonly("pan", &AimResult::pan)
      .def_readonly("tilt", &AimResult::tilt)
      .def_readonly("error_rad", &AimResult::error_rad)
      .def_readonly("iterations", &AimResult::iterations)
      .def_readonly("why", &AimResult::why);

  py::class_<PanTiltHead>(m, "PanTiltHead")
      .def(py::init<>())
      .def_readwrite("base_rotation", &PanTiltHead::base_rotation)
      .def_readwrite("base_translation", &PanTiltHead::base_translation)
      .def_readwrite("pan", &PanTiltHead::pan)
      .def_readwrite("tilt", &PanTiltHead::tilt)
      .def_readwrite("mount_rotation", &PanTiltHead::mount_rotation)
      .def_readwrite("mount_translation", &PanTiltHead::mount_translation)
      .def_readwrite("pan_limits", &PanTiltHead::pan_limits)
      .def_readwrite("tilt_limits", &PanTiltHead::tilt_limits)
      .def_static("ceiling_mounted", &PanTiltHead::CeilingMounted, py::arg("position"),
                  py::arg("yaw_rad"))
      .def("to_params", [](const PanTiltHead& h) {
        const auto p = h.ToParams();
        return Eigen::Matrix<double, 20, 1>(p.data());
      })
      .def("set_params",
           [](PanTiltHead& h, const Eigen::Matrix<double, 20, 1>& p) { h.SetParams(p.data()); })
      .def("world_from_cam",
           [](const PanTiltHead& h, double pan, double tilt) {
             return RigidToTuple(h.WorldFromCam(pan, tilt));
           },
           py::arg("pan"), py::arg("tilt"), "(R, t) with point_in_world = R @ point_in_cam + t")
      .def("cam_from_world",
           [](const PanTiltHead& h, double pan, double tilt) {
             return RigidToTuple(h.CamFromWorld(pan, tilt));
           },
           py::arg("pan"), py::arg("tilt"))
      .def("is_valid",
           [](const PanTiltHead& h) {
             std::string why;
             const bool ok = h.IsValid(&why);
             return py::make_tuple(ok, why);
           })
      .def("aim_at", &AimAt, py::arg("target_in_world"), py::arg("pan_hint") = 0.0,
           py::arg("tilt_hint") = 0.0, py::arg("tolerance_rad") = 1e-12);

  py::class_<Camera>(m, "Camera")
      .def(py::init<std::string, Intrinsics, PanTiltHead>(), py::arg("id"), py::arg("intrinsics"),
           py::arg("head"))
      .def_property_readonly("id", &Camera::id)
      .def_property_readonly("intrinsics", &Camera::intrinsics)
      .def_property_readonly("head", &Camera::head)
      .def_property_readonly("pan", &Camera::pan)
      .def_property_readonly("tilt", &Camera::tilt)
      .def("set_angles", &Camera::SetAngles, py::arg("pan"), py::arg("tilt"))
      .def_property_readonly("center", &Camera::Center)
      .def_property_readonly("optical_axis", &Camera::OpticalAxis)
      .def("cam_from_world", [](const Camera& c) { return RigidToTuple(c.cam_from_world()); })
      .def("project",
           [](const Camera& c, const Eigen::Ref<const PointsX3>& pts) {
             PointsX2 px;
             Eigen::Matrix<bool, Eigen::Dynamic, 1> valid, in_image;
             c.Project(pts, &px, &valid, &in_image);
             return py::make_tuple(px, valid, in_image);
           },
           py::arg("points_in_world"),
           "(N, 3) world points (mm) -> (pixels (N, 2), valid (N,), in_image (N,))")
      .def("unproject",
           [](const Camera& c, const Eigen::Ref<const PointsX2>& px) {
             PointsX3 dirs;
             c.Unproject(px, &dirs);
             return dirs;
           },
           py::arg("pixels"), "(N, 2) pixels -> (N, 3) unit world directions from `center`");
}

}  // namespace ptm::bindings
