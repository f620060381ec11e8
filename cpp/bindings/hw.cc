// Bindings of ptm/hw: register map, Modbus driver client, simulated driver server, HeadLink,
// encoder interpolation, tracking controller. Blocking calls release the GIL.
#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "common.h"
#include "options.h"
#include "ptm/hw/driver_client.h"
#include "ptm/hw/head_link.h"
#include "ptm/hw/head_poller.h"
#include "ptm/hw/interpolate.h"
#include "ptm/hw/register_map.h"
#include "ptm/hw/sim_driver_server.h"
#include "ptm/hw/tracking.h"

namespace py = pybind11;

namespace ptm::bindings {

using namespace ptm::hw;  // NOLINT

namespace {
// check() as every bound options struct has it (BindOptions): None, or ValueError with the why.
void CheckOrRaise(bool ok, const std::string& why) {
  if (!ok) throw py::value_error(why);
}
using GilFree = py::call_guard<py::gil_scoped_release>;

// A DriverClient read as Python sees it: (HwStatus, the reading), the GIL released while the
// request is on the wire.
template <typename Reading>
py::tuple ReadReleased(DriverClient& c, Axis axis, Status (DriverClient::*read)(Axis, Reading*)) {
  Reading r;
  Status s;
  {
    py::gil_scoped_release release;
    s = (c.*read)(axis, &r);
  }
  return py::make_tuple(s, r);
}
}  // namespace

void BindHw(py::module_& m) {
  py::enum_<RegisterTable>(m, "RegisterTable")
      .value("HOLDING", RegisterTable::kHolding)
      .value("INPUT", RegisterTable::kInput);
  py::enum_<WordOrder>(m, "WordOrder")
      .value("HIGH_FIRST", WordOrder::kHighFirst)
      .value("LOW_FIRST", WordOrder::kLowFirst);
  py::enum_<DriveProfile>(m, "DriveProfile", "How a driver is commanded (see register_map.h)")
      .value("COMMAND_VALUE", DriveProfile::kCommandValue)
      .value("ORIENTAL_AZ", DriveProfile::kOrientalAz)
      .value("CIA402", DriveProfile::kCia402);
  py::enum_<Protocol>(m, "ModbusProtocol").value("TCP", Protocol::kTcp).value("RTU", Protocol::kRtu);
  py::enum_<Axis>(m, "Axis").value("PAN", Axis::kPan).value("TILT", Axis::kTilt);
  py::enum_<StatusCode>(m, "HwStatusCode")
      .value("OK", StatusCode::kOk)
      .value("TIMEOUT", StatusCode::kTimeout)
      .value("CONNECTION", StatusCode::kConnection)
      .value("EXCEPTION", StatusCode::kException)
      .value("OUT_OF_RANGE", StatusCode::kOutOfRange)
      .value("INVALID_ARGUMENT", StatusCode::kInvalidArgument)
      .value("IO", StatusCode::kIo);
  py::enum_<HeadState>(m, "HeadState")
      .value("IDLE", HeadState::kIdle)
      .value("OK", HeadState::kOk)
      .value("UNKNOWN", HeadState::kUnknown)
      .value("RECONNECTING", HeadState::kReconnecting)
      .value("SHUTDOWN", HeadState::kShutdown);
  py::enum_<DriveState>(m, "DriveState", "What a head's driver reports about its servo")
      .value("OK", DriveState::kOk)
      .value("DISABLED", DriveState::kDisabled)
      .value("ALARM", DriveState::kAlarm)
      .value("NOT_FOLLOWING", DriveState::kNotFollowing);
  m.def("drive_state_name", &DriveStateName, py::arg("state"),
        "'ok', 'disabled', 'alarm' or 'not-following'");
  py::enum_<ServerFault>(m, "ServerFault")
      .value("NONE", ServerFault::kNone)
      .value("SILENT", ServerFault::kSilent)
      .value("EXCEPTION", ServerFault::kException)
      .value("DISCONNECT", ServerFault::kDisconnect)
      .value("OUT_OF_RANGE", ServerFault::kOutOfRange);
  py::enum_<InterpolationFlag>(m, "InterpolationFlag")
      .value("OK", InterpolationFlag::kOk)
      .value("EXTRAPOLATED", InterpolationFlag::kExtrapolated)
      .value("GAP", InterpolationFlag::kGap)
      .value("OUT_OF_RANGE", InterpolationFlag::kOutOfRange)
      .value("EMPTY", InterpolationFlag::kEmpty);
  py::enum_<TrackMode>(m, "TrackMode")
      .value("TRACKING", TrackMode::kTracking)
      .value("HOLDING", TrackMode::kHolding)
      .value("SEARCHING", TrackMode::kSearching);

  py::class_<RegisterField>(m, "RegisterField", "One quantity in a driver's register space")
      .def(py::init<>())
      .def_readwrite("address", &RegisterField::address)
      .def_readwrite("num_words", &RegisterField::num_words)
      .def_readwrite("is_signed", &RegisterField::is_signed)
      .def_readwrite("word_order", &RegisterField::word_order)
      .def_readwrite("table", &RegisterField::table)
      .def_readwrite("scale", &RegisterField::scale)
      .def_readwrite("offset", &RegisterField::offset)
      .def_property_readonly("present", &RegisterField::present)
      .def("to_counts", [](const RegisterField& f, double v) -> py::object {
        int64_t c;
        if (!f.ToCounts(v, &c)) return py::none();
        return py::int_(c);
      })
      .def("from_counts", &RegisterField::FromCounts)
      .def("encode", [](const RegisterField& f, int64_t c) {
        uint16_t w[2] = {0, 0};
        f.EncodeCounts(c, w);
        return std::vector<int>(w, w + f.num_words);
      })
      .def("decode", [](const RegisterField& f, const std::vector<int>& words) {
        if (static_cast<int>(words.size()) != f.num_words) {
          throw std::invalid_argument("RegisterField.decode: expected " + std::to_string(f.num_words) +
                                      " words, got " + std::to_string(words.size()));
        }
        uint16_t w[2] = {0, 0};
        for (size_t i = 0; i < words.size(); ++i) w[i] = static_cast<uint16_t>(words[i]);
        return f.DecodeCounts(w);
      });

  py::class_<RegisterMap>(m, "RegisterMap", "A motor driver's register map (see register_map.h)")
      .def(py::init<>())
      .def_static("default", &RegisterMap::Default)
      .def_static("oriental_az", &RegisterMap::OrientalAz)
      .def_static("cia402_lexium32", &RegisterMap::Cia402Lexium32)
      .def_readwrite("profile", &RegisterMap::profile)
      .def_readwrite("mode", &RegisterMap::mode)
      .def_readwrite("trigger", &RegisterMap::trigger)
      .def_readwrite("latch_control", &RegisterMap::latch_control)
      .def_readwrite("latch_status", &RegisterMap::latch_status)
      .def_readwrite("latch_position", &RegisterMap::latch_position)
      .def_readwrite("latch_count", &RegisterMap::latch_count)
      .def_readwrite("control_reset", &RegisterMap::control_reset)
      .def_readwrite("target_position", &RegisterMap::target_position)
      .def_readwrite("target_velocity", &RegisterMap::target_velocity)
      .def_readwrite("actual_position", &RegisterMap::actual_position)
      .def_readwrite("actual_velocity", &RegisterMap::actual_velocity)
      .def_readwrite("status", &RegisterMap::status)
      .def_readwrite("alarm", &RegisterMap::alarm)
      .def_readwrite("control", &RegisterMap::control)
      .def_readwrite("timestamp", &RegisterMap::timestamp)
      .def_readwrite("control_disable", &RegisterMap::control_disable)
      .def_readwrite("control_enable", &RegisterMap::control_enable)
      .def_readwrite("control_home", &RegisterMap::control_home)
      .def_readwrite("status_enabled_bit", &RegisterMap::status_enabled_bit)
      .def_readwrite("status_homed_bit", &RegisterMap::status_homed_bit)
      .def_readwrite("status_moving_bit", &RegisterMap::status_moving_bit)
      .def_readwrite("status_alarm_bit", &RegisterMap::status_alarm_bit)
      .def_readwrite("min_position_rad", &RegisterMap::min_position_rad)
      .def_readwrite("max_position_rad", &RegisterMap::max_position_rad)
      .def("check", [](const RegisterMap& r) {
        std::string why;
        CheckOrRaise(r.Check(&why), why);
      });

  py::class_<Status>(m, "HwStatus")
      .def_readonly("code", &Status::code)
      .def_readonly("message", &Status::message)
      .def_property_readonly("ok", &Status::ok)
      .def("__bool__", &Status::ok)
      .def("__repr__", [](const Status& s) {
        return std::string("HwStatus(") + StatusCodeName(s.code) + (s.ok() ? "" : ", '" + s.message + "'") + ")";
      });

  py::class_<DriverOptions>(m, "DriverOptions", "Transport and unit ids of one motor driver")
      .def(py::init<>())
      .def_readwrite("protocol", &DriverOptions::protocol)
      .def_readwrite("host", &DriverOptions::host)
      .def_readwrite("port", &DriverOptions::port)
      .def_readwrite("serial_device", &DriverOptions::serial_device)
      .def_readwrite("baud", &DriverOptions::baud)
      .def_readwrite("parity", &DriverOptions::parity)
      .def_readwrite("data_bits", &DriverOptions::data_bits)
      .def_readwrite("stop_bits", &DriverOptions::stop_bits)
      .def_readwrite("pan_unit", &DriverOptions::pan_unit)
      .def_readwrite("tilt_unit", &DriverOptions::tilt_unit)
      .def_readwrite("response_timeout_ms", &DriverOptions::response_timeout_ms)
      .def_readwrite("retries", &DriverOptions::retries)
      .def_readwrite("name", &DriverOptions::name)
      .def("endpoint", &DriverOptions::Endpoint)
      .def("check", [](const DriverOptions& o) {
        std::string why;
        CheckOrRaise(o.Check(&why), why);
      });

  py::class_<LatchReading>(m, "LatchReading", "A driver's position latch (DriverClient.read_latch)")
      .def_readonly("stored", &LatchReading::stored)
      .def_readonly("position_counts", &LatchReading::position_counts)
      .def_readonly("position_rad", &LatchReading::position_rad)
      .def_readonly("has_count", &LatchReading::has_count)
      .def_readonly("count", &LatchReading::count)
      .def_readonly("host_timestamp_ns", &LatchReading::host_timestamp_ns);
  py::class_<AxisReading>(m, "AxisReading")
      .def_readonly("host_timestamp_ns", &AxisReading::host_timestamp_ns)
      .def_readonly("request_duration_ns", &AxisReading::request_duration_ns)
      .def_readonly("has_driver_timestamp", &AxisReading::has_driver_timestamp)
      .def_readonly("driver_timestamp_ns", &AxisReading::driver_timestamp_ns)
      .def_readonly("position_counts", &AxisReading::position_counts)
      .def_readonly("position_rad", &AxisReading::position_rad)
      .def_readonly("has_velocity", &AxisReading::has_velocity)
      .def_readonly("velocity_rad_s", &AxisReading::velocity_rad_s)
      .def_readonly("status_word", &AxisReading::status_word)
      .def_readonly("alarm_code", &AxisReading::alarm_code)
      .def_readonly("enabled", &AxisReading::enabled)
      .def_readonly("homed", &AxisReading::homed)
      .def_readonly("moving", &AxisReading::moving)
      .def_readonly("alarm", &AxisReading::alarm);

  py::class_<DriverClient>(m, "DriverClient", "Modbus TCP / RTU client of one pan-tilt driver")
      .def(py::init<DriverOptions, RegisterMap>(), py::arg("options"), py::arg("register_map"))
      .def_property_readonly("options", &DriverClient::options)
      .def_property_readonly("register_map", &DriverClient::map)
      .def_property_readonly("connected", &DriverClient::connected)
      .def("connect", &DriverClient::Connect, GilFree())
      .def("close", &DriverClient::Close, GilFree())
      .def("set_enabled", &DriverClient::SetEnabled, py::arg("axis"), py::arg("enabled"), GilFree())
      .def("home", &DriverClient::Home, py::arg("axis"), GilFree())
      .def("reset_alarm", &DriverClient::ResetAlarm, py::arg("axis"), GilFree())
      .def("arm_latch", &DriverClient::ArmLatch, py::arg("axis"), py::arg("continuous") = false, GilFree())
      .def("read_latch", [](DriverClient& c, Axis axis) { return ReadReleased(c, axis, &DriverClient::ReadLatch); },
           py::arg("axis"), "-> (HwStatus, LatchReading)")
      .def("write_target", &DriverClient::WriteTarget, py::arg("axis"), py::arg("position_rad"), GilFree())
      .def("write_target_velocity", &DriverClient::WriteTargetVelocity, py::arg("axis"),
           py::arg("velocity_rad_s"), GilFree())
      .def("read_axis", [](DriverClient& c, Axis axis) { return ReadReleased(c, axis, &DriverClient::ReadAxis); },
           py::arg("axis"), "-> (HwStatus, AxisReading)")
      .def_property_readonly("num_requests", &DriverClient::num_requests)
      .def_property_readonly("num_failures", &DriverClient::num_failures);

  py::class_<SimDriverServerOptions>(m, "SimDriverServerOptions")
      .def(py::init<>())
      .def_readwrite("host", &SimDriverServerOptions::host)
      .def_readwrite("port", &SimDriverServerOptions::port)
      .def_readwrite("pan_unit", &SimDriverServerOptions::pan_unit)
      .def_readwrite("tilt_unit", &SimDriverServerOptions::tilt_unit)
      .def_readwrite("pan_motor", &SimDriverServerOptions::pan_motor)
      .def_readwrite("tilt_motor", &SimDriverServerOptions::tilt_motor)
      .def_readwrite("initial_pan_rad", &SimDriverServerOptions::initial_pan_rad)
      .def_readwrite("initial_tilt_rad", &SimDriverServerOptions::initial_tilt_rad)
      .def_readwrite("home_pan_rad", &SimDriverServerOptions::home_pan_rad)
      .def_readwrite("home_tilt_rad", &SimDriverServerOptions::home_tilt_rad)
      .def_readwrite("start_enabled", &SimDriverServerOptions::start_enabled)
      .def_readwrite("realtime", &SimDriverServerOptions::realtime);

  py::class_<SimDriverServer>(m, "SimDriverServer",
                              "The simulated motor model behind a real Modbus TCP server on loopback")
      .def(py::init<SimDriverServerOptions, RegisterMap>(), py::arg("options"), py::arg("register_map"))
      .def("start", &SimDriverServer::Start, GilFree())
      .def("stop", &SimDriverServer::Stop, GilFree())
      .def_property_readonly("running", &SimDriverServer::running)
      .def_property_readonly("port", &SimDriverServer::port)
      .def_property("fault", &SimDriverServer::fault, &SimDriverServer::SetFault)
      .def("advance_to", &SimDriverServer::AdvanceTo, py::arg("t_ns"), GilFree())
      .def_property_readonly("now_ns", &SimDriverServer::now_ns)
      .def("true_angle_rad", &SimDriverServer::true_angle_rad, py::arg("axis"))
      .def("target_rad", &SimDriverServer::target_rad, py::arg("axis"))
      .def("enabled", &SimDriverServer::enabled, py::arg("axis"))
      .def("reset", &SimDriverServer::Reset, py::arg("boot_ms") = 0.0, GilFree(),
           "The driver resets: connections dropped, refused for boot_ms, clock from 0, servos off")
      .def("set_alarm", &SimDriverServer::SetAlarm, py::arg("axis"), py::arg("code"),
           "An alarm (code 1..65535) on one axis: servo off, enable refused until clear_alarm")
      .def("clear_alarm", &SimDriverServer::ClearAlarm, py::arg("axis"))
      .def("set_stuck", &SimDriverServer::SetStuck, py::arg("axis"), py::arg("stuck"),
           "The axis no longer moves (servo on): a jam, a load beyond the drive's torque")
      .def("alarm_code", &SimDriverServer::alarm_code, py::arg("axis"))
      .def("stuck", &SimDriverServer::stuck, py::arg("axis"))
      .def_property_readonly("num_resets", &SimDriverServer::num_resets)
      .def_property_readonly("num_requests", &SimDriverServer::num_requests);

  py::class_<HeadSample>(m, "HeadSample")
      .def(py::init<>())
      .def_readwrite("timestamp_ns", &HeadSample::timestamp_ns)
      .def_readwrite("has_driver_timestamp", &HeadSample::has_driver_timestamp)
      .def_readwrite("driver_timestamp_ns", &HeadSample::driver_timestamp_ns)
      .def_readwrite("pan_rad", &HeadSample::pan_rad)
      .def_readwrite("tilt_rad", &HeadSample::tilt_rad)
      .def_readwrite("pan_velocity_rad_s", &HeadSample::pan_velocity_rad_s)
      .def_readwrite("tilt_velocity_rad_s", &HeadSample::tilt_velocity_rad_s)
      .def_readwrite("pan_status", &HeadSample::pan_status)
      .def_readwrite("tilt_status", &HeadSample::tilt_status)
      .def_readwrite("pan_alarm", &HeadSample::pan_alarm)
      .def_readwrite("tilt_alarm", &HeadSample::tilt_alarm);

  py::class_<InterpolationOptions>(m, "InterpolationOptions")
      .def(py::init<>())
      .def_readwrite("max_gap_ns", &InterpolationOptions::max_gap_ns)
      .def_readwrite("max_extrapolation_ns", &InterpolationOptions::max_extrapolation_ns);
  py::class_<InterpolatedAngles>(m, "InterpolatedAngles")
      .def_readonly("flag", &InterpolatedAngles::flag)
      .def_readonly("pan_rad", &InterpolatedAngles::pan_rad)
      .def_readonly("tilt_rad", &InterpolatedAngles::tilt_rad)
      .def_property_readonly("usable", &InterpolatedAngles::usable);
  m.def("interpolate_head_angles",
        [](const std::vector<HeadSample>& samples, int64_t t_ns, const InterpolationOptions& o) {
          return InterpolateHeadAngles(samples, t_ns, o);
        },
        py::arg("samples"), py::arg("t_ns"), py::arg("options") = InterpolationOptions{},
        "Head angles at t_ns from samples sorted by timestamp_ns (linear; flags extrapolation, "
        "gaps, out of range)");

  py::class_<DriverClockSync>(m, "DriverClockSync",
                              "Maps a driver's latch clock onto the host steady clock (min round trip)")
      .def(py::init<int64_t, int>(), py::arg("wrap_ns"), py::arg("window") = 256)
      .def("add", &DriverClockSync::Add, py::arg("host_midpoint_ns"), py::arg("round_trip_ns"),
           py::arg("driver_raw_ns"))
      .def_property_readonly("ready", &DriverClockSync::ready)
      .def("to_host", &DriverClockSync::ToHost, py::arg("driver_raw_ns"))
      .def_property_readonly("offset_ns", &DriverClockSync::offset_ns)
      .def_property_readonly("uncertainty_ns", &DriverClockSync::uncertainty_ns);

  py::class_<HeadLinkOptions>(m, "HeadLinkOptions")
      .def(py::init<>())
      .def_readwrite("backoff_initial_ms", &HeadLinkOptions::backoff_initial_ms)
      .def_readwrite("backoff_factor", &HeadLinkOptions::backoff_factor)
      .def_readwrite("backoff_max_ms", &HeadLinkOptions::backoff_max_ms)
      .def_readwrite("history_size", &HeadLinkOptions::history_size)
      .def_readwrite("enable_on_connect", &HeadLinkOptions::enable_on_connect)
      .def_readwrite("home_on_connect", &HeadLinkOptions::home_on_connect)
      .def_readwrite("stamp_with_poll_time", &HeadLinkOptions::stamp_with_poll_time)
      .def_readwrite("use_driver_clock", &HeadLinkOptions::use_driver_clock)
      .def_readwrite("clock_sync_window", &HeadLinkOptions::clock_sync_window)
      .def_readwrite("min_pan_rad", &HeadLinkOptions::min_pan_rad)
      .def_readwrite("max_pan_rad", &HeadLinkOptions::max_pan_rad)
      .def_readwrite("min_tilt_rad", &HeadLinkOptions::min_tilt_rad)
      .def_readwrite("max_tilt_rad", &HeadLinkOptions::max_tilt_rad)
      .def_readwrite("max_following_error_rad", &HeadLinkOptions::max_following_error_rad)
      .def_readwrite("not_following_ms", &HeadLinkOptions::not_following_ms)
      .def_readwrite("enable_settle_ms", &HeadLinkOptions::enable_settle_ms)
      .def("check", [](const HeadLinkOptions& o) {
        std::string why;
        CheckOrRaise(o.Check(&why), why);
      });

  py::class_<HeadLink>(m, "HeadLink", "One camera's pan-tilt head: driver link + ok/unknown/reconnecting state")
      .def(py::init([](std::string id, DriverOptions d, RegisterMap map, HeadLinkOptions o,
                       py::object log) {
             LogSink sink;
             if (!log.is_none()) {
               auto fn = std::make_shared<py::function>(log.cast<py::function>());
               sink = [fn](const std::string& line) {
                 py::gil_scoped_acquire gil;
                 (*fn)(line);
               };
             }
             return std::make_unique<HeadLink>(std::move(id), std::move(d), std::move(map), o, sink);
           }),
           py::arg("camera_id"), py::arg("driver"), py::arg("register_map"),
           py::arg("options") = HeadLinkOptions{}, py::arg("log") = py::none())
      .def_property_readonly("camera_id", &HeadLink::camera_id)
      .def("poll", &HeadLink::Poll, py::arg("now_ns"), GilFree())
      .def("command", &HeadLink::Command, py::arg("pan_rad"), py::arg("tilt_rad"))
      .def("latest_sample", &HeadLink::LatestSample)
      .def_property_readonly("state", &HeadLink::State)
      .def_property_readonly("drive", &HeadLink::Drive, "DriveState from the last successful poll")
      .def_property_readonly("drive_detail", &HeadLink::drive_detail,
                             "e.g. 'tilt alarm 0x0031', 'pan servo off'; '' when ok")
      .def("request_enable", &HeadLink::RequestEnable,
           "An operator's re-enable: the next poll enables both axes")
      .def("angles_at", &HeadLink::AnglesAt, py::arg("t_ns"), py::arg("options") = InterpolationOptions{})
      .def("history", &HeadLink::History)
      .def("shutdown", &HeadLink::Shutdown, GilFree())
      .def_property_readonly("last_error", &HeadLink::last_error)
      .def_property_readonly("num_polls", &HeadLink::num_polls)
      .def_property_readonly("num_faults", &HeadLink::num_faults)
      .def_property_readonly("num_drive_faults", &HeadLink::num_drive_faults)
      .def_property_readonly("num_failed_attempts", &HeadLink::num_failed_attempts)
      .def_property_readonly("num_log_lines", &HeadLink::num_log_lines);
  py::class_<HeadPoller>(m, "HeadPoller", "Polls HeadLinks at a fixed rate, one C++ thread per link")
      .def(py::init<std::vector<HeadLink*>, double>(), py::arg("links"), py::arg("rate_hz"),
           py::keep_alive<1, 2>())
      .def("start", &HeadPoller::Start)
      .def("stop", &HeadPoller::Stop, GilFree())
      .def_property_readonly("running", &HeadPoller::running)
      .def_property_readonly("num_links", &HeadPoller::num_links)
      .def_property_readonly("num_cycles", &HeadPoller::num_cycles, "cycles of the least polled link")
      .def("link_cycles", &HeadPoller::link_cycles, py::arg("link"))
      .def_property_readonly("num_overruns", &HeadPoller::num_overruns)
      .def_property_readonly("max_cycle_ns", &HeadPoller::max_cycle_ns);
  m.def("steady_now_ns", &SteadyNowNs, "The steady clock HeadLink stamps samples with, ns");

  constexpr double kDegPerRad = 180.0 / 3.14159265358979323846;  // files speak degrees
  BindOptions<TrackingOptions>(m, "TrackingOptions", "The heads' tracking controller (tracking.h)",
                               CheckWhy<TrackingOptions>)
      .field("latency_s", &TrackingOptions::latency_s, "exposure to motor command latency (prediction horizon), s")
      .field("velocity_smoothing", &TrackingOptions::velocity_smoothing, "weight of a new velocity estimate, (0, 1]")
      .field("max_speed_mm_s", &TrackingOptions::max_speed_mm_s, "predicted subject speeds clamp here, mm/s")
      .scaled("max_velocity_deg_s", "max_velocity_rad_s", &TrackingOptions::max_velocity_rad_s, kDegPerRad,
              "axis velocity limit of the commands, deg/s")
      .scaled("max_acceleration_deg_s2", "max_acceleration_rad_s2", &TrackingOptions::max_acceleration_rad_s2,
              kDegPerRad, "axis acceleration limit of the commands, deg/s^2")
      .scaled("deadband_deg", "deadband_rad", &TrackingOptions::deadband_rad, kDegPerRad,
              "goal changes below this on both axes are ignored, deg")
      .field("min_markers", &TrackingOptions::min_markers, "fewest finite markers that count as the subject seen")
      .field("lost_hold_s", &TrackingOptions::lost_hold_s, "heads hold this long after losing the subject, s")
      .field("search_period_s", &TrackingOptions::search_period_s, "period of the search figure, s")
      .field("search_min_mm", &TrackingOptions::search_min_mm, "search rectangle on the floor, min (x, y), mm")
      .field("search_max_mm", &TrackingOptions::search_max_mm, "search rectangle on the floor, max (x, y), mm")
      .field("search_height_mm", &TrackingOptions::search_height_mm, "height of the search target, mm")
      .field("log_capacity", &TrackingOptions::log_capacity, "log entries kept (oldest dropped); 0 = no log");

  py::class_<AimRegion>(m, "AimRegion")
      .def(py::init<>())
      .def(py::init([](std::vector<int> idx, Eigen::Vector3d off) { return AimRegion{std::move(idx), off}; }),
           py::arg("marker_indices"), py::arg("offset_mm") = Eigen::Vector3d::Zero())
      .def_readwrite("marker_indices", &AimRegion::marker_indices)
      .def_readwrite("offset_mm", &AimRegion::offset_mm);

  py::class_<HeadCommand>(m, "HeadCommand")
      .def_readonly("pan_rad", &HeadCommand::pan_rad)
      .def_readonly("tilt_rad", &HeadCommand::tilt_rad)
      .def_readonly("goal_pan_rad", &HeadCommand::goal_pan_rad)
      .def_readonly("goal_tilt_rad", &HeadCommand::goal_tilt_rad)
      .def_readonly("target_in_world", &HeadCommand::target_in_world)
      .def_readonly("reachable", &HeadCommand::reachable)
      .def_readonly("mode", &HeadCommand::mode)
      .def_readonly("available", &HeadCommand::available);

  py::class_<TrackingController>(m, "TrackingController",
                                 "Aims every pan-tilt camera at the predicted subject (tracking.h)")
      .def(py::init([](std::vector<PanTiltHead> heads, const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>>& start,
                       TrackingOptions o) {
             std::vector<Eigen::Vector2d> s;
             for (Eigen::Index i = 0; i < start.rows(); ++i) s.emplace_back(start(i, 0), start(i, 1));
             return std::make_unique<TrackingController>(std::move(heads), std::move(s), o);
           }),
           py::arg("heads"), py::arg("start"), py::arg("options") = TrackingOptions{},
           "heads: list of PanTiltHead; start: (C, 2) pan, tilt rad")
      .def_property_readonly("num_cameras", &TrackingController::num_cameras)
      .def_property_readonly("options", &TrackingController::options)
      .def("set_latency", &TrackingController::SetLatency, py::arg("latency_s"))
      .def("set_region", &TrackingController::SetRegion, py::arg("camera"), py::arg("region"))
      .def("set_available", &TrackingController::SetAvailable, py::arg("camera"), py::arg("available"),
           "False: the head cannot follow (drive fault); it gets no command until True again")
      .def("available", &TrackingController::available, py::arg("camera"))
      .def_property_readonly("num_covering", &TrackingController::num_covering)
      .def("update",
           [](TrackingController& c, const Eigen::Ref<const PointsX3>& markers, int64_t t_ns,
              std::optional<Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>> measured) {
             std::vector<Eigen::Vector2d> meas;
             if (measured) {
               if (measured->rows() != c.num_cameras()) {
                 throw std::invalid_argument("TrackingController.update: measured must be (" +
                                             std::to_string(c.num_cameras()) + ", 2), got (" +
                                             std::to_string(measured->rows()) + ", 2)");
               }
               for (Eigen::Index i = 0; i < measured->rows(); ++i) meas.emplace_back((*measured)(i, 0), (*measured)(i, 1));
             }
             std::vector<HeadCommand> out;
             {
               py::gil_scoped_release release;
               out = c.Update(markers, t_ns, meas);
             }
             return out;
           },
           py::arg("markers"), py::arg("timestamp_ns"), py::arg("measured") = py::none(),
           "markers (N, 3) mm (NaN rows missing), timestamp ns, measured (C, 2) rad (NaN unknown) "
           "-> list of HeadCommand")
      .def_property_readonly("commands", &TrackingController::commands)
      .def_property_readonly("mode", &TrackingController::mode)
      .def_property_readonly("predicted_target", &TrackingController::predicted_target)
      .def("log",
           [](const TrackingController& c) {
             const auto& log = c.log();
             const auto n = static_cast<py::ssize_t>(log.size());
             py::array_t<int64_t> t(n);
             py::array_t<int32_t> cam(n), mode(n);
             py::array_t<bool> available(n);
             auto av = available.mutable_unchecked<1>();
             py::array_t<double> cmd({n, py::ssize_t{2}}), meas({n, py::ssize_t{2}});
             auto tt = t.mutable_unchecked<1>();
             auto cc = cam.mutable_unchecked<1>();
             auto mm = mode.mutable_unchecked<1>();
             auto cd = cmd.mutable_unchecked<2>();
             auto me = meas.mutable_unchecked<2>();
             for (py::ssize_t i = 0; i < n; ++i) {
               const TrackingLogEntry& e = log[i];
               tt(i) = e.timestamp_ns;
               cc(i) = e.camera;
               mm(i) = static_cast<int32_t>(e.mode);
               av(i) = e.available;
               cd(i, 0) = e.commanded_pan_rad;
               cd(i, 1) = e.commanded_tilt_rad;
               me(i, 0) = e.measured_pan_rad;
               me(i, 1) = e.measured_tilt_rad;
             }
             py::dict d;
             d["timestamp_ns"] = t;
             d["camera"] = cam;
             d["mode"] = mode;
             d["available"] = available;
             d["commanded_rad"] = cmd;
             d["measured_rad"] = meas;
             return d;
           },
           "The log as arrays: timestamp_ns (K,), camera (K,), mode (K,), available (K,), "
           "commanded_rad (K, 2), "
           "measured_rad (K, 2) (NaN where unknown)")
      .def("clear_log", &TrackingController::ClearLog);
}

}  // namespace ptm::bindings
