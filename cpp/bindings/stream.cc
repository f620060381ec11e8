// Bindings of ptm/stream: the QTM real-time protocol server (StreamServer) and its value types.
// Only type conversion; the server's own thread does the work, Publish() is cheap.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <optional>
#include <stdexcept>

#include "common.h"
#include "options.h"
#include "ptm/stream/server.h"

namespace py = pybind11;

namespace ptm::bindings {

namespace {

using stream::BodyDefinition;
using stream::BodyPose;
using stream::CameraInfo;
using stream::Frame;
using stream::Parameters;
using stream::Server;
using stream::ServerOptions;
using stream::SkeletonDefinition;
using stream::SkeletonPose;

using Rows3 = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::vector<std::array<double, 3>> ToPoints(const Rows3& a, const char* what) {
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw std::invalid_argument(std::string(what) + ": expected an (N, 3) array, got ndim " + std::to_string(a.ndim()));
  std::vector<std::array<double, 3>> out(static_cast<size_t>(a.shape(0)));
  auto r = a.unchecked<2>();
  for (py::ssize_t i = 0; i < a.shape(0); ++i) out[i] = {r(i, 0), r(i, 1), r(i, 2)};
  return out;
}

std::array<double, 9> ToRotation(const Rows3& a, const char* what) {
  if (a.ndim() != 2 || a.shape(0) != 3 || a.shape(1) != 3)
    throw std::invalid_argument(std::string(what) + ": expected a (3, 3) rotation");
  std::array<double, 9> R;
  auto r = a.unchecked<2>();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R[3 * i + j] = r(i, j);
  return R;
}

py::dict StatsDict(const stream::ServerStats& s) {
  py::dict d;
  d["frames_published"] = s.frames_published;
  d["frames_rejected"] = s.frames_rejected;
  d["ingress_dropped"] = s.ingress_dropped;
  d["frames_sent"] = s.frames_sent;
  d["frames_dropped"] = s.frames_dropped;
  d["bytes_sent"] = s.bytes_sent;
  d["clients_accepted"] = s.clients_accepted;
  d["clients_dropped"] = s.clients_dropped;
  d["commands"] = s.commands;
  d["command_errors"] = s.command_errors;
  d["clients_connected"] = s.clients_connected;
  d["clients_streaming"] = s.clients_streaming;
  return d;
}

}  // namespace

void BindStream(py::module_& m) {
  py::enum_<stream::Event>(m, "StreamEvent")
      .value("CONNECTED", stream::Event::kConnected)
      .value("CONNECTION_CLOSED", stream::Event::kConnectionClosed)
      .value("CAPTURE_STARTED", stream::Event::kCaptureStarted)
      .value("CAPTURE_STOPPED", stream::Event::kCaptureStopped)
      .value("CALIBRATION_STARTED", stream::Event::kCalibrationStarted)
      .value("CALIBRATION_STOPPED", stream::Event::kCalibrationStopped)
      .value("RT_FROM_FILE_STARTED", stream::Event::kRtFromFileStarted)
      .value("RT_FROM_FILE_STOPPED", stream::Event::kRtFromFileStopped)
      .value("CAMERA_SETTINGS_CHANGED", stream::Event::kCameraSettingsChanged)
      .value("QTM_SHUTTING_DOWN", stream::Event::kQtmShuttingDown);

  BindOptions<ServerOptions>(m, "StreamServerOptions", "The QTM real-time protocol server",
                             CheckThrows<ServerOptions>)
      .field("bind_address", &ServerOptions::bind_address, "interface to listen on; 0.0.0.0 for all (opt in)")
      .field("command_port", &ServerOptions::command_port, "TCP little-endian command port; 0 = any free port")
      .field("legacy_port", &ServerOptions::legacy_port, "extra TCP port, same protocol (QTM: 22222); 0 = off")
      .field("discovery_port", &ServerOptions::discovery_port, "UDP discovery port; 0 = any free port, -1 = off")
      .field("max_clients", &ServerOptions::max_clients, "further connections get an error and are closed")
      .field("queue_frames", &ServerOptions::queue_frames, "per-client bound on queued data packets")
      .field("ingress_frames", &ServerOptions::ingress_frames, "bound on frames published but not dispatched")
      .field("max_packet_bytes", &ServerOptions::max_packet_bytes, "larger inbound packets drop the client")
      .field("max_backlog_bytes", &ServerOptions::max_backlog_bytes, "unread replies beyond this drop the client")
      .field("send_buffer_bytes", &ServerOptions::send_buffer_bytes,
             "kernel send buffer per client (SO_SNDBUF), bytes; 0 = system default")
      .field("partial_packet_timeout_ms", &ServerOptions::partial_packet_timeout_ms,
             "a client stuck mid-packet this long is dropped, ms")
      .field("allow_udp_redirect", &ServerOptions::allow_udp_redirect, "allow StreamFrames UDP to another host")
      .field("server_name", &ServerOptions::server_name, "discovery answer and QTMVersion text");

  py::class_<BodyDefinition>(m, "StreamBody")
      .def(py::init([](std::string name, std::vector<std::string> point_names, const Rows3& points_mm,
                       uint32_t rgb_color) {
             BodyDefinition b;
             b.name = std::move(name);
             b.point_names = std::move(point_names);
             b.points_mm = ToPoints(points_mm, "StreamBody points_mm");
             b.rgb_color = rgb_color;
             if (!b.point_names.empty() && b.point_names.size() != b.points_mm.size())
               throw std::invalid_argument("StreamBody '" + b.name + "': " + std::to_string(b.point_names.size()) +
                                           " point names for " + std::to_string(b.points_mm.size()) + " points");
             return b;
           }),
           py::arg("name"), py::arg("point_names"), py::arg("points_mm"), py::arg("rgb_color") = 0x00ff00)
      .def_readonly("name", &BodyDefinition::name)
      .def_readonly("point_names", &BodyDefinition::point_names);

  py::class_<SkeletonDefinition>(m, "StreamSkeleton")
      .def(py::init([](std::string name, std::vector<std::string> segment_names, std::vector<int> parents,
                       const Rows3& offsets_mm) {
             SkeletonDefinition d;
             d.name = std::move(name);
             const auto off = ToPoints(offsets_mm, "StreamSkeleton offsets_mm");
             if (parents.size() != segment_names.size() || off.size() != segment_names.size())
               throw std::invalid_argument("StreamSkeleton '" + d.name + "': segment_names, parents and offsets_mm "
                                           "must have one entry per segment");
             for (size_t i = 0; i < segment_names.size(); ++i) {
               if (parents[i] >= static_cast<int>(i) || parents[i] < -1)
                 throw std::invalid_argument("StreamSkeleton '" + d.name + "': segment " + segment_names[i] +
                                             " must come after its parent");
               d.segments.push_back({segment_names[i], static_cast<uint32_t>(i + 1), parents[i], off[i]});
             }
             return d;
           }),
           py::arg("name"), py::arg("segment_names"), py::arg("parents"), py::arg("offsets_mm"))
      .def_readonly("name", &SkeletonDefinition::name);

  py::class_<CameraInfo>(m, "StreamCamera")
      .def(py::init([](int id, std::array<double, 3> position_mm, const Rows3& world_from_cam_rotation, double pan_rad,
                       double tilt_rad, int width, int height, double focal_px, std::string model) {
             CameraInfo c;
             c.id = id;
             c.position_mm = position_mm;
             c.rotation = ToRotation(world_from_cam_rotation, "StreamCamera world_from_cam_rotation");
             c.pan_rad = pan_rad;
             c.tilt_rad = tilt_rad;
             c.width = width;
             c.height = height;
             c.focal_px = focal_px;
             c.model = std::move(model);
             return c;
           }),
           py::arg("id"), py::arg("position_mm"), py::arg("world_from_cam_rotation"), py::arg("pan_rad") = 0.0,
           py::arg("tilt_rad") = 0.0, py::arg("width") = 0, py::arg("height") = 0, py::arg("focal_px") = 0.0,
           py::arg("model") = "ptmocap pan-tilt")
      .def_readonly("id", &CameraInfo::id);

  py::class_<Server>(m, "StreamServer",
                     "QTM real-time protocol server (qtm-rt, Qualisys SDK, motioncapture 'qualisys' clients)")
      .def(py::init<ServerOptions>(), py::arg("options") = ServerOptions{})
      .def("start",
           [](Server& s) {
             std::string err;
             bool ok;
             {
               py::gil_scoped_release release;
               ok = s.Start(&err);
             }
             if (!ok) throw std::runtime_error(err);
           })
      .def("stop", [](Server& s) {
        py::gil_scoped_release release;
        s.Stop();
      })
      .def_property_readonly("running", &Server::running)
      .def_property_readonly("command_port", &Server::command_port)
      .def_property_readonly("legacy_port", &Server::legacy_port)
      .def_property_readonly("discovery_port", &Server::discovery_port)
      .def(
          "set_parameters",
          [](Server& s, double frequency_hz, std::vector<std::string> labels,
             std::vector<std::pair<std::string, std::string>> bones, std::vector<BodyDefinition> bodies,
             std::vector<CameraInfo> cameras, std::string calibration_time, std::vector<SkeletonDefinition> skeletons) {
            if (!(frequency_hz > 0)) throw std::invalid_argument("set_parameters: frequency_hz must be > 0");
            Parameters p;
            p.skeletons = std::move(skeletons);
            p.frequency_hz = frequency_hz;
            p.labels = std::move(labels);
            p.bones = std::move(bones);
            p.bodies = std::move(bodies);
            p.cameras = std::move(cameras);
            p.calibration_time = std::move(calibration_time);
            s.SetParameters(p);
          },
          py::arg("frequency_hz"), py::arg("labels"), py::arg("bones") = std::vector<std::pair<std::string, std::string>>{},
          py::arg("bodies") = std::vector<BodyDefinition>{}, py::arg("cameras") = std::vector<CameraInfo>{},
          py::arg("calibration_time") = "", py::arg("skeletons") = std::vector<SkeletonDefinition>{})
      .def("set_cameras", &Server::SetCameras, py::arg("cameras"))
      .def(
          "publish",
          [](Server& s, uint32_t frame_number, int64_t timestamp_us, const Rows3& points_mm,
             std::optional<py::array_t<double, py::array::c_style | py::array::forcecast>> residuals_mm,
             std::optional<Rows3> body_positions_mm, std::optional<py::array_t<double, py::array::c_style | py::array::forcecast>> body_rotations,
             std::optional<py::array_t<double, py::array::c_style | py::array::forcecast>> body_residuals_mm,
             std::optional<Rows3> unlabeled_mm, std::optional<std::vector<uint32_t>> unlabeled_ids,
             std::optional<std::vector<std::pair<Rows3, py::array_t<double, py::array::c_style | py::array::forcecast>>>>
                 skeletons) {
            Frame f;
            f.frame_number = frame_number;
            f.timestamp_us = timestamp_us;
            f.points_mm = ToPoints(points_mm, "publish points_mm");
            if (residuals_mm) {
              if (residuals_mm->ndim() != 1 || static_cast<size_t>(residuals_mm->shape(0)) != f.points_mm.size())
                throw std::invalid_argument("publish residuals_mm: expected (" + std::to_string(f.points_mm.size()) + ",)");
              f.residuals_mm.assign(residuals_mm->data(), residuals_mm->data() + residuals_mm->shape(0));
            }
            if (body_positions_mm) {
              const auto pos = ToPoints(*body_positions_mm, "publish body_positions_mm");
              f.bodies.resize(pos.size());
              for (size_t i = 0; i < pos.size(); ++i) f.bodies[i].position_mm = pos[i];
              if (body_rotations) {
                const auto& r = *body_rotations;
                if (r.ndim() != 3 || static_cast<size_t>(r.shape(0)) != pos.size() || r.shape(1) != 3 || r.shape(2) != 3)
                  throw std::invalid_argument("publish body_rotations: expected (" + std::to_string(pos.size()) + ", 3, 3)");
                for (size_t i = 0; i < pos.size(); ++i)
                  std::copy(r.data() + 9 * i, r.data() + 9 * i + 9, f.bodies[i].rotation.begin());
              }
              if (body_residuals_mm) {
                const auto& r = *body_residuals_mm;
                if (r.ndim() != 1 || static_cast<size_t>(r.shape(0)) != pos.size())
                  throw std::invalid_argument("publish body_residuals_mm: expected (" + std::to_string(pos.size()) + ",)");
                for (size_t i = 0; i < pos.size(); ++i) f.bodies[i].residual_mm = r.data()[i];
              }
            }
            if (unlabeled_mm) f.unlabeled_mm = ToPoints(*unlabeled_mm, "publish unlabeled_mm");
            if (unlabeled_ids) {
              if (unlabeled_ids->size() != f.unlabeled_mm.size())
                throw std::invalid_argument("publish unlabeled_ids: one id per unlabeled marker expected");
              f.unlabeled_ids = std::move(*unlabeled_ids);
            }
            if (skeletons) {
              for (const auto& [pos_rows, quats] : *skeletons) {
                const auto pos = ToPoints(pos_rows, "publish skeletons positions_mm");
                if (quats.ndim() != 2 || static_cast<size_t>(quats.shape(0)) != pos.size() || quats.shape(1) != 4)
                  throw std::invalid_argument("publish skeletons: rotations_xyzw expected (" +
                                              std::to_string(pos.size()) + ", 4)");
                SkeletonPose sp;
                sp.segments.resize(pos.size());
                for (size_t i = 0; i < pos.size(); ++i) {
                  sp.segments[i].position_mm = pos[i];
                  std::copy(quats.data() + 4 * i, quats.data() + 4 * i + 4, sp.segments[i].rotation_xyzw.begin());
                }
                f.skeletons.push_back(std::move(sp));
              }
            }
            s.Publish(f);
          },
          py::arg("frame_number"), py::arg("timestamp_us"), py::arg("points_mm"), py::arg("residuals_mm") = py::none(),
          py::arg("body_positions_mm") = py::none(), py::arg("body_rotations") = py::none(),
          py::arg("body_residuals_mm") = py::none(), py::arg("unlabeled_mm") = py::none(),
          py::arg("unlabeled_ids") = py::none(), py::arg("skeletons") = py::none(),
          "Queue one frame: (M, 3) labeled points (NaN missing), optional (M,) residuals, (B, 3) body "
          "positions (NaN untracked), (B, 3, 3) world_from_body rotations, (B,) residuals, (U, 3) unlabeled, "
          "skeletons: per set_parameters skeleton a pair ((S, 3) segment origins mm, (S, 4) world_from_segment "
          "quaternions x y z w), NaN untracked.")
      .def("send_event", &Server::SendEvent, py::arg("event"))
      .def("stats", [](const Server& s) { return StatsDict(s.Stats()); })
      .def("clients", [](const Server& s) {
        py::list out;
        for (const auto& c : s.Clients()) {
          py::dict d;
          d["id"] = c.id;
          d["peer"] = c.peer;
          d["streaming"] = c.streaming;
          d["udp"] = c.udp;
          d["components"] = c.components;
          d["frames_sent"] = c.frames_sent;
          d["frames_dropped"] = c.frames_dropped;
          d["version"] = c.version;
          out.append(d);
        }
        return out;
      });
}

}  // namespace ptm::bindings
