"""
ptmocap C++ engine
"""
from __future__ import annotations
import collections.abc
import numpy
import numpy.typing
import typing
__all__: list[str] = ['AimRegion', 'AimResult', 'AngleStatus', 'ArticulatedBody', 'Axis', 'AxisReading', 'BLOB_MERGED', 'BLOB_SATURATED', 'BLOB_SPLIT', 'BLOB_TOUCHES_BORDER', 'BLOB_TOUCHES_ROI', 'BodyModelData', 'CalibStatus', 'CalibrationFrame', 'Camera', 'Capsule', 'DhLink', 'DriveState', 'DriverClient', 'DriverClockSync', 'DriverOptions', 'EncoderReading', 'EncoderTrack', 'ExtraBand', 'ExtraModel', 'ExtractOptions', 'FRAME_ANGLES_OUT_OF_RANGE', 'FRAME_BAD_FLAGS_SIZE', 'FRAME_FEWER_THAN_TWO_CAMERAS', 'FRAME_INVALID_CENTROIDS', 'FRAME_UNKNOWN_CAMERA', 'FRAME_UNKNOWN_POSE', 'FixedGhost', 'GenicamOptions', 'HeadCommand', 'HeadLink', 'HeadLinkOptions', 'HeadPoller', 'HeadSample', 'HeadState', 'HwStatus', 'HwStatusCode', 'InterpolatedAngles', 'InterpolationFlag', 'InterpolationOptions', 'Intrinsics', 'JointCalibrationOptions', 'JointCalibrationSummary', 'JointLimits', 'LabelMethod', 'LabelResult', 'Labeler', 'LabelerOptions', 'LinkBand', 'LinkJoint', 'LinkModel', 'MarkerExtractor', 'ModbusProtocol', 'MotorAxis', 'MotorAxisOptions', 'POINT_FROM_MERGED', 'POINT_TWO_VIEWS', 'PanTiltCalibrationOptions', 'PanTiltCalibrationSummary', 'PanTiltHead', 'PanTiltUnit', 'ParameterEstimate', 'PartModel', 'PartResult', 'PidGains', 'PolyhedraScene', 'PolyhedraSceneOptions', 'ReconstructOptions', 'Reconstructor', 'RegisterField', 'RegisterMap', 'RegisterTable', 'RenderOptions', 'RobustLoss', 'SIM_FLAG_DRAWN', 'SIM_FLAG_IN_FRONT', 'SIM_FLAG_IN_VIEW', 'SIM_FLAG_MISSING', 'SIM_FLAG_OCCLUDED_BY_BODY', 'SIM_FLAG_OCCLUDED_BY_MARKER', 'ServerFault', 'SimDriverServer', 'SimDriverServerOptions', 'SimFrameData', 'SimStudio', 'SimStudioOptions', 'StreamBody', 'StreamCamera', 'StreamEvent', 'StreamServer', 'StreamServerOptions', 'ThresholdMode', 'TrackMode', 'TrackingController', 'TrackingOptions', 'WordOrder', 'angle_status_name', 'calibrate_joint', 'calibrate_pan_tilt', 'calibrate_pan_tilt_sequential', 'camera_param_names', 'canonical_head', 'centre_error_mm', 'circle_rect_area', 'drive_state_name', 'estimate_background', 'head_gauge_fixed_indices', 'interpolate_head_angles', 'make_scene_model', 'make_table1_case', 'numbered_subject_names', 'optical_axis_error_mm', 'pointing_error_mm', 'pose_log_prior', 'random_polyhedron', 'relative_rotation_log_prior', 'render_disks', 'simulate_pan_tilt_sweep', 'steady_now_ns']
class Intrinsics:
    @staticmethod
    def from_params(arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[7, 1]"], arg1: typing.SupportsInt | typing.SupportsIndex, arg2: typing.SupportsInt | typing.SupportsIndex) -> Intrinsics:
        ...
    def __init__(self) -> None:
        ...
    def __repr__(self) -> str:
        ...
    def horizontal_fov_rad(self) -> float:
        ...
    def is_valid(self) -> tuple[bool, str]:
        ...
    def project(self, points_in_cam: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 3]", "flags.c_contiguous"]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 2]"]:
        """
        (N, 3) camera-frame points (mm) -> (N, 2) pixels (NaN behind)
        """
    def to_params(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[7, 1]"]:
        ...
    def unproject(self, pixels: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 2]", "flags.c_contiguous"]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 3]"]:
        """
        (N, 2) pixels -> (N, 3) unit rays in the camera frame
        """
    @property
    def alpha(self) -> float:
        ...
    @alpha.setter
    def alpha(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def cx(self) -> float:
        ...
    @cx.setter
    def cx(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def cy(self) -> float:
        ...
    @cy.setter
    def cy(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def height(self) -> int:
        ...
    @height.setter
    def height(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def k1(self) -> float:
        ...
    @k1.setter
    def k1(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def k2(self) -> float:
        ...
    @k2.setter
    def k2(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def p1(self) -> float:
        ...
    @p1.setter
    def p1(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def p2(self) -> float:
        ...
    @p2.setter
    def p2(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def width(self) -> int:
        ...
    @width.setter
    def width(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
class DhLink:
    @typing.overload
    def __init__(self) -> None:
        ...
    @typing.overload
    def __init__(self, theta_offset: typing.SupportsFloat | typing.SupportsIndex = 0.0, alpha: typing.SupportsFloat | typing.SupportsIndex = 0.0, d: typing.SupportsFloat | typing.SupportsIndex = 0.0, a: typing.SupportsFloat | typing.SupportsIndex = 0.0) -> None:
        ...
    @property
    def a(self) -> float:
        ...
    @a.setter
    def a(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def alpha(self) -> float:
        ...
    @alpha.setter
    def alpha(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def d(self) -> float:
        ...
    @d.setter
    def d(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def theta_offset(self) -> float:
        ...
    @theta_offset.setter
    def theta_offset(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class JointLimits:
    def __init__(self, min: typing.SupportsFloat | typing.SupportsIndex, max: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    def contains(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> bool:
        ...
    @property
    def max(self) -> float:
        ...
    @max.setter
    def max(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min(self) -> float:
        ...
    @min.setter
    def min(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class AimResult:
    @property
    def error_rad(self) -> float:
        ...
    @property
    def iterations(self) -> int:
        ...
    @property
    def ok(self) -> bool:
        ...
    @property
    def pan(self) -> float:
        ...
    @property
    def tilt(self) -> float:
        ...
    @property
    def why(self) -> str:
        ...
class PanTiltHead:
    pan: DhLink
    pan_limits: JointLimits
    tilt: DhLink
    tilt_limits: JointLimits
    @staticmethod
    def ceiling_mounted(position: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"], yaw_rad: typing.SupportsFloat | typing.SupportsIndex) -> PanTiltHead:
        ...
    def __init__(self) -> None:
        ...
    def aim_at(self, target_in_world: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"], pan_hint: typing.SupportsFloat | typing.SupportsIndex = 0.0, tilt_hint: typing.SupportsFloat | typing.SupportsIndex = 0.0, tolerance_rad: typing.SupportsFloat | typing.SupportsIndex = 1e-12) -> AimResult:
        ...
    def cam_from_world(self, pan: typing.SupportsFloat | typing.SupportsIndex, tilt: typing.SupportsFloat | typing.SupportsIndex) -> tuple:
        ...
    def is_valid(self) -> tuple[bool, str]:
        ...
    def set_params(self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[20, 1]"]) -> None:
        ...
    def to_params(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[20, 1]"]:
        ...
    def world_from_cam(self, pan: typing.SupportsFloat | typing.SupportsIndex, tilt: typing.SupportsFloat | typing.SupportsIndex) -> tuple:
        """
        (R, t) with point_in_world = R @ point_in_cam + t
        """
    @property
    def base_rotation(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @base_rotation.setter
    def base_rotation(self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"]) -> None:
        ...
    @property
    def base_translation(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @base_translation.setter
    def base_translation(self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"]) -> None:
        ...
    @property
    def mount_rotation(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @mount_rotation.setter
    def mount_rotation(self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"]) -> None:
        ...
    @property
    def mount_translation(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @mount_translation.setter
    def mount_translation(self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"]) -> None:
        ...
class Camera:
    def __init__(self, id: str, intrinsics: Intrinsics, head: PanTiltHead) -> None:
        ...
    def cam_from_world(self) -> tuple:
        ...
    def project(self, points_in_world: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 3]", "flags.c_contiguous"]) -> tuple[typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 2]"], typing.Annotated[numpy.typing.NDArray[numpy.bool], "[m, 1]"], typing.Annotated[numpy.typing.NDArray[numpy.bool], "[m, 1]"]]:
        """
        (N, 3) world points (mm) -> (pixels (N, 2), valid (N,), in_image (N,))
        """
    def set_angles(self, pan: typing.SupportsFloat | typing.SupportsIndex, tilt: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    def unproject(self, pixels: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 2]", "flags.c_contiguous"]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 3]"]:
        """
        (N, 2) pixels -> (N, 3) unit world directions from `center`
        """
    @property
    def center(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @property
    def head(self) -> PanTiltHead:
        ...
    @property
    def id(self) -> str:
        ...
    @property
    def intrinsics(self) -> Intrinsics:
        ...
    @property
    def optical_axis(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @property
    def pan(self) -> float:
        ...
    @property
    def tilt(self) -> float:
        ...
class MotorAxisOptions:
    @typing.overload
    def __init__(self, data: dict[str, typing.Any]) -> None:
        ...
    @typing.overload
    def __init__(self, **fields: typing.Any) -> None:
        ...
    @staticmethod
    def from_dict(data: dict[str, typing.Any] | None, section: str = "", base: MotorAxisOptions | None = None) -> MotorAxisOptions:
        ...
    def todict(self) -> dict[str, typing.Any]:
        ...
    @staticmethod
    def fields() -> dict[str, str]:
        ...
    def check(self) -> None:
        ...
    """
    One direct-drive axis: plant, PID spec, limits, encoder
    """
    @property
    def control_rate_hz(self) -> float:
        ...
    @control_rate_hz.setter
    def control_rate_hz(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def counts_per_rev(self) -> int:
        ...
    @counts_per_rev.setter
    def counts_per_rev(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def damping_nms(self) -> float:
        ...
    @damping_nms.setter
    def damping_nms(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def inertia_kgm2(self) -> float:
        ...
    @inertia_kgm2.setter
    def inertia_kgm2(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def integral_time_s(self) -> float:
        ...
    @integral_time_s.setter
    def integral_time_s(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def load_torque_nm(self) -> float:
        ...
    @load_torque_nm.setter
    def load_torque_nm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_acceleration_rad_s2(self) -> float:
        ...
    @max_acceleration_rad_s2.setter
    def max_acceleration_rad_s2(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_angle_rad(self) -> float:
        ...
    @max_angle_rad.setter
    def max_angle_rad(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_torque_nm(self) -> float:
        ...
    @max_torque_nm.setter
    def max_torque_nm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_velocity_rad_s(self) -> float:
        ...
    @max_velocity_rad_s.setter
    def max_velocity_rad_s(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_angle_rad(self) -> float:
        ...
    @min_angle_rad.setter
    def min_angle_rad(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def overshoot(self) -> float:
        ...
    @overshoot.setter
    def overshoot(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def rise_time_s(self) -> float:
        ...
    @rise_time_s.setter
    def rise_time_s(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class PidGains:
    @property
    def kd(self) -> float:
        ...
    @property
    def ki(self) -> float:
        ...
    @property
    def kp(self) -> float:
        ...
    @property
    def omega_n(self) -> float:
        ...
    @property
    def zeta(self) -> float:
        ...
class EncoderReading:
    def __repr__(self) -> str:
        ...
    @property
    def angle_rad(self) -> float:
        ...
    @property
    def counts(self) -> int:
        ...
    @property
    def timestamp_ns(self) -> int:
        ...
class MotorAxis:
    """
    Direct-drive axis with a PID position loop (transport-free)
    """
    def __init__(self, options: MotorAxisOptions, angle_rad: typing.SupportsFloat | typing.SupportsIndex = 0.0) -> None:
        ...
    def advance_to(self, timestamp_ns: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def read_encoder(self) -> EncoderReading:
        ...
    def reset(self, angle_rad: typing.SupportsFloat | typing.SupportsIndex, timestamp_ns: typing.SupportsInt | typing.SupportsIndex = 0) -> None:
        ...
    def set_load_torque(self, load_torque_nm: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    def set_target(self, angle_rad: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    def step(self, dt_s: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def angle_rad(self) -> float:
        ...
    @property
    def gains(self) -> PidGains:
        ...
    @property
    def options(self) -> MotorAxisOptions:
        ...
    @property
    def reference_rad(self) -> float:
        ...
    @property
    def target_rad(self) -> float:
        ...
    @property
    def timestamp_ns(self) -> int:
        ...
    @property
    def torque_nm(self) -> float:
        ...
    @property
    def velocity_rad_s(self) -> float:
        ...
class PanTiltUnit:
    """
    The pan and tilt axes of one head
    """
    def __init__(self, pan: MotorAxisOptions, tilt: MotorAxisOptions, pan_rad: typing.SupportsFloat | typing.SupportsIndex = 0.0, tilt_rad: typing.SupportsFloat | typing.SupportsIndex = 0.0) -> None:
        ...
    def advance_to(self, timestamp_ns: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def read_encoders(self) -> tuple[EncoderReading, EncoderReading]:
        ...
    def reset(self, pan_rad: typing.SupportsFloat | typing.SupportsIndex, tilt_rad: typing.SupportsFloat | typing.SupportsIndex, timestamp_ns: typing.SupportsInt | typing.SupportsIndex = 0) -> None:
        ...
    def set_target(self, pan_rad: typing.SupportsFloat | typing.SupportsIndex, tilt_rad: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    def step(self, dt_s: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def pan(self) -> MotorAxis:
        ...
    @property
    def tilt(self) -> MotorAxis:
        ...
class RenderOptions:
    @typing.overload
    def __init__(self, data: dict[str, typing.Any]) -> None:
        ...
    @typing.overload
    def __init__(self, **fields: typing.Any) -> None:
        ...
    @staticmethod
    def from_dict(data: dict[str, typing.Any] | None, section: str = "", base: RenderOptions | None = None) -> RenderOptions:
        ...
    def todict(self) -> dict[str, typing.Any]:
        ...
    @staticmethod
    def fields() -> dict[str, str]:
        ...
    def check(self) -> None:
        ...
    @property
    def background_dn(self) -> float:
        ...
    @background_dn.setter
    def background_dn(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def edge_steps(self) -> int:
        ...
    @edge_steps.setter
    def edge_steps(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def edge_width_px(self) -> float:
        ...
    @edge_width_px.setter
    def edge_width_px(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def hot_pixel_dn(self) -> float:
        ...
    @hot_pixel_dn.setter
    def hot_pixel_dn(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def hot_pixel_fraction(self) -> float:
        ...
    @hot_pixel_fraction.setter
    def hot_pixel_fraction(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def motion_blur_samples(self) -> int:
        ...
    @motion_blur_samples.setter
    def motion_blur_samples(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def read_noise_dn(self) -> float:
        ...
    @read_noise_dn.setter
    def read_noise_dn(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class GenicamOptions:
    """A GenICam camera (GigE Vision, USB3 Vision) opened through Aravis"""
    @typing.overload
    def __init__(self, data: dict[str, typing.Any]) -> None:
        ...
    @typing.overload
    def __init__(self, **fields: typing.Any) -> None:
        ...
    @staticmethod
    def from_dict(data: dict[str, typing.Any] | None, section: str = "", base: GenicamOptions | None = None) -> GenicamOptions:
        ...
    def todict(self) -> dict[str, typing.Any]:
        ...
    @staticmethod
    def fields() -> dict[str, str]:
        ...
    def check(self) -> None:
        ...
    @property
    def id(self) -> str:
        ...
    @id.setter
    def id(self, arg0: str) -> None:
        ...
    @property
    def width_px(self) -> int:
        ...
    @width_px.setter
    def width_px(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def height_px(self) -> int:
        ...
    @height_px.setter
    def height_px(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def offset_x_px(self) -> int:
        ...
    @offset_x_px.setter
    def offset_x_px(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def offset_y_px(self) -> int:
        ...
    @offset_y_px.setter
    def offset_y_px(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def exposure_us(self) -> float:
        ...
    @exposure_us.setter
    def exposure_us(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def gain_db(self) -> float:
        ...
    @gain_db.setter
    def gain_db(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def trigger_source(self) -> str:
        ...
    @trigger_source.setter
    def trigger_source(self, arg0: str) -> None:
        ...
    @property
    def ptp(self) -> bool:
        ...
    @ptp.setter
    def ptp(self, arg0: bool) -> None:
        ...
    @property
    def num_buffers(self) -> int:
        ...
    @num_buffers.setter
    def num_buffers(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def queue_frames(self) -> int:
        ...
    @queue_frames.setter
    def queue_frames(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def frame_timeout_ms(self) -> int:
        ...
    @frame_timeout_ms.setter
    def frame_timeout_ms(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def failures_before_reconnect(self) -> int:
        ...
    @failures_before_reconnect.setter
    def failures_before_reconnect(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def reconnect_every_ms(self) -> int:
        ...
    @reconnect_every_ms.setter
    def reconnect_every_ms(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
class FixedGhost:
    @typing.overload
    def __init__(self, data: dict[str, typing.Any]) -> None:
        ...
    @typing.overload
    def __init__(self, **fields: typing.Any) -> None:
        ...
    @typing.overload
    def __init__(self, camera: typing.SupportsInt | typing.SupportsIndex, u: typing.SupportsFloat | typing.SupportsIndex = 0.0, v: typing.SupportsFloat | typing.SupportsIndex = 0.0, radius_px: typing.SupportsFloat | typing.SupportsIndex = 2.0, peak_dn: typing.SupportsFloat | typing.SupportsIndex = 150.0) -> None:
        ...
    @staticmethod
    def from_dict(data: dict[str, typing.Any] | None, section: str = "", base: FixedGhost | None = None) -> FixedGhost:
        ...
    def todict(self) -> dict[str, typing.Any]:
        ...
    @staticmethod
    def fields() -> dict[str, str]:
        ...
    def check(self) -> None:
        ...
    @property
    def camera(self) -> int:
        ...
    @camera.setter
    def camera(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def peak_dn(self) -> float:
        ...
    @peak_dn.setter
    def peak_dn(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def radius_px(self) -> float:
        ...
    @radius_px.setter
    def radius_px(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def u(self) -> float:
        ...
    @u.setter
    def u(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def v(self) -> float:
        ...
    @v.setter
    def v(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class Capsule:
    """
    Body capsule whose ends are means of marker indices
    """
    def __init__(self, end_a: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex], end_b: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex], radius_mm: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def end_a(self) -> list[int]:
        ...
    @end_a.setter
    def end_a(self, arg0: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex]) -> None:
        ...
    @property
    def end_b(self) -> list[int]:
        ...
    @end_b.setter
    def end_b(self, arg0: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex]) -> None:
        ...
    @property
    def radius_mm(self) -> float:
        ...
    @radius_mm.setter
    def radius_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class SimStudioOptions:
    marker_occlusion: bool
    render: RenderOptions
    @typing.overload
    def __init__(self, data: dict[str, typing.Any]) -> None:
        ...
    @typing.overload
    def __init__(self, **fields: typing.Any) -> None:
        ...
    @staticmethod
    def from_dict(data: dict[str, typing.Any] | None, section: str = "", base: SimStudioOptions | None = None) -> SimStudioOptions:
        ...
    def todict(self) -> dict[str, typing.Any]:
        ...
    @staticmethod
    def fields() -> dict[str, str]:
        ...
    def check(self) -> None:
        ...
    @property
    def encoder_rate_hz(self) -> float:
        ...
    @encoder_rate_hz.setter
    def encoder_rate_hz(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def exposure_us(self) -> float:
        ...
    @exposure_us.setter
    def exposure_us(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def fixed_ghosts(self) -> list[FixedGhost]:
        ...
    @fixed_ghosts.setter
    def fixed_ghosts(self, arg0: collections.abc.Sequence[FixedGhost]) -> None:
        ...
    @property
    def frame_rate_hz(self) -> float:
        ...
    @frame_rate_hz.setter
    def frame_rate_hz(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def ghost_peak_dn(self) -> float:
        ...
    @ghost_peak_dn.setter
    def ghost_peak_dn(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def ghost_radius_px(self) -> float:
        ...
    @ghost_radius_px.setter
    def ghost_radius_px(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def marker_diameter_mm(self) -> float:
        ...
    @marker_diameter_mm.setter
    def marker_diameter_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def near_mm(self) -> float:
        ...
    @near_mm.setter
    def near_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def peak_dn_at_reference(self) -> float:
        ...
    @peak_dn_at_reference.setter
    def peak_dn_at_reference(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def random_ghosts_per_frame(self) -> float:
        ...
    @random_ghosts_per_frame.setter
    def random_ghosts_per_frame(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def reference_distance_mm(self) -> float:
        ...
    @reference_distance_mm.setter
    def reference_distance_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def seed(self) -> int:
        ...
    @seed.setter
    def seed(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
class SimFrameData:
    """
    Raw output of SimStudio.render_frame
    """
    @property
    def cam_from_world_rotation(self) -> numpy.typing.NDArray[numpy.float64]:
        ...
    @property
    def cam_from_world_translation(self) -> numpy.typing.NDArray[numpy.float64]:
        ...
    @property
    def encoder_angles(self) -> numpy.typing.NDArray[numpy.float64]:
        ...
    @property
    def encoder_counts(self) -> numpy.typing.NDArray[numpy.int64]:
        """
        (C, 2) int64 pan/tilt encoder counts latched at the frame time
        """
    @property
    def encoder_log(self) -> tuple[numpy.typing.NDArray[numpy.int32], numpy.typing.NDArray[numpy.int64], numpy.typing.NDArray[numpy.int64], numpy.typing.NDArray[numpy.float64]]:
        """
        (camera (N,) int32, timestamp_ns (N,) int64, counts (N, 2) int64, angles (N, 2) rad)
        """
    @property
    def flags(self) -> numpy.typing.NDArray[numpy.uint8]:
        ...
    @property
    def frame_index(self) -> int:
        ...
    @property
    def ghosts(self) -> list:
        """
        per camera a (K, 4) array [u, v, radius_px, peak_dn] of the ghosts drawn
        """
    @property
    def images(self) -> numpy.typing.NDArray[numpy.uint8]:
        """
        (C, H, W) uint8 images (a view kept alive by the array)
        """
    @property
    def pan_tilt(self) -> numpy.typing.NDArray[numpy.float64]:
        ...
    @property
    def pixels(self) -> numpy.typing.NDArray[numpy.float64]:
        ...
    @property
    def points(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 3]"]:
        ...
    @property
    def radius_px(self) -> numpy.typing.NDArray[numpy.float64]:
        ...
    @property
    def timestamp_ns(self) -> int:
        ...
class SimStudio:
    """
    Genlocked pan-tilt cameras, motors and renderer
    """
    def __init__(self, cameras: collections.abc.Sequence[Camera], motors: collections.abc.Sequence[tuple[MotorAxisOptions, MotorAxisOptions]], home: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 2]", "flags.c_contiguous"], options: SimStudioOptions, capsules: collections.abc.Sequence[Capsule] = []) -> None:
        ...
    def camera(self, index: typing.SupportsInt | typing.SupportsIndex) -> Camera:
        ...
    def frame_timestamp_ns(self, frame_index: typing.SupportsInt | typing.SupportsIndex) -> int:
        ...
    def hot_pixels(self, camera: typing.SupportsInt | typing.SupportsIndex) -> numpy.typing.NDArray[numpy.int32]:
        """
        (K, 2) int32 [u, v] of the camera's hot pixels
        """
    def render_frame(self, frame_index: typing.SupportsInt | typing.SupportsIndex, points: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 3]"], points_open: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 3]"] | None = None, points_close: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 3]"] | None = None) -> SimFrameData:
        """
        Advances the motors to t_k and renders frame k of (M, 3) world points (NaN = missing)
        """
    def set_target(self, camera: typing.SupportsInt | typing.SupportsIndex, pan_rad: typing.SupportsFloat | typing.SupportsIndex, tilt_rad: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    def unit(self, index: typing.SupportsInt | typing.SupportsIndex) -> PanTiltUnit:
        ...
    @property
    def now_ns(self) -> int:
        ...
    @property
    def num_cameras(self) -> int:
        ...
class PolyhedraSceneOptions:
    def __init__(self) -> None:
        ...
    @property
    def max_angle_rad(self) -> float:
        ...
    @max_angle_rad.setter
    def max_angle_rad(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_frequency_hz(self) -> float:
        ...
    @max_frequency_hz.setter
    def max_frequency_hz(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_markers_per_body(self) -> int:
        ...
    @max_markers_per_body.setter
    def max_markers_per_body(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def min_distance_gap_mm(self) -> float:
        ...
    @min_distance_gap_mm.setter
    def min_distance_gap_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_frequency_hz(self) -> float:
        ...
    @min_frequency_hz.setter
    def min_frequency_hz(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_markers_per_body(self) -> int:
        ...
    @min_markers_per_body.setter
    def min_markers_per_body(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def min_separation_mm(self) -> float:
        ...
    @min_separation_mm.setter
    def min_separation_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def num_bodies(self) -> int:
        ...
    @num_bodies.setter
    def num_bodies(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def num_distractors(self) -> int:
        ...
    @num_distractors.setter
    def num_distractors(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def num_harmonics(self) -> int:
        ...
    @num_harmonics.setter
    def num_harmonics(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def seed(self) -> int:
        ...
    @seed.setter
    def seed(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def size_mm(self) -> float:
        ...
    @size_mm.setter
    def size_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def volume_max_mm(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @volume_max_mm.setter
    def volume_max_mm(self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"]) -> None:
        ...
    @property
    def volume_min_mm(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @volume_min_mm.setter
    def volume_min_mm(self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"]) -> None:
        ...
class PolyhedraScene:
    """
    Random rigid polyhedra + distractors, smooth motion
    """
    def __init__(self, options: PolyhedraSceneOptions, shapes: collections.abc.Sequence[typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 3]"]] = []) -> None:
        ...
    def positions(self, times_s: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]) -> numpy.typing.NDArray[numpy.float64]:
        """
        (T,) s -> (T, M, 3) mm
        """
    def world_from_body(self, body: typing.SupportsInt | typing.SupportsIndex, times_s: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]) -> tuple[numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.float64]]:
        """
        (R (T, 3, 3), t (T, 3)): world_from_body
        """
    @property
    def body_of_marker(self) -> list[int]:
        ...
    @property
    def labels(self) -> list[str]:
        ...
    @property
    def num_bodies(self) -> int:
        ...
    @property
    def num_markers(self) -> int:
        ...
    @property
    def shapes(self) -> list[typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 3]"]]:
        ...
class ThresholdMode:
    """
    Members:

      FIXED

      ADAPTIVE
    """
    ADAPTIVE: typing.ClassVar[ThresholdMode]
    FIXED: typing.ClassVar[ThresholdMode]
    __members__: typing.ClassVar[dict[str, ThresholdMode]]
    @typing.overload
    def __eq__(self, other: ThresholdMode) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: ThresholdMode) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class ExtractOptions:
    split_merged: bool
    threshold_mode: ThresholdMode
    @typing.overload
    def __init__(self, data: dict[str, typing.Any]) -> None:
        ...
    @typing.overload
    def __init__(self, **fields: typing.Any) -> None:
        ...
    @staticmethod
    def from_dict(data: dict[str, typing.Any] | None, section: str = "", base: ExtractOptions | None = None) -> ExtractOptions:
        ...
    def todict(self) -> dict[str, typing.Any]:
        ...
    @staticmethod
    def fields() -> dict[str, str]:
        ...
    def check(self) -> None:
        ...
    @property
    def background_col_step(self) -> int:
        ...
    @background_col_step.setter
    def background_col_step(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def background_dn(self) -> float:
        ...
    @background_dn.setter
    def background_dn(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def background_row_step(self) -> int:
        ...
    @background_row_step.setter
    def background_row_step(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def background_smoothing(self) -> float:
        ...
    @background_smoothing.setter
    def background_smoothing(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def threshold_from_previous_frame(self) -> bool:
        ...
    @threshold_from_previous_frame.setter
    def threshold_from_previous_frame(self, arg0: bool) -> None:
        ...
    @property
    def centroid_margin_px(self) -> int:
        ...
    @centroid_margin_px.setter
    def centroid_margin_px(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_area_px(self) -> int:
        ...
    @max_area_px.setter
    def max_area_px(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_blobs(self) -> int:
        ...
    @max_blobs.setter
    def max_blobs(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_elongation(self) -> float:
        ...
    @max_elongation.setter
    def max_elongation(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def merged_elongation(self) -> float:
        ...
    @merged_elongation.setter
    def merged_elongation(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def merged_fill(self) -> float:
        ...
    @merged_fill.setter
    def merged_fill(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def merged_min_area_px(self) -> int:
        ...
    @merged_min_area_px.setter
    def merged_min_area_px(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def min_area_px(self) -> int:
        ...
    @min_area_px.setter
    def min_area_px(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def min_contrast_dn(self) -> float:
        ...
    @min_contrast_dn.setter
    def min_contrast_dn(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def saturation_dn(self) -> int:
        ...
    @saturation_dn.setter
    def saturation_dn(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def threshold_dn(self) -> int:
        ...
    @threshold_dn.setter
    def threshold_dn(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def threshold_k_sigma(self) -> float:
        ...
    @threshold_k_sigma.setter
    def threshold_k_sigma(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class MarkerExtractor:
    def __init__(self, options: ExtractOptions = ..., roi_mask: typing.Any = None) -> None:
        ...
    def extract(self, image: numpy.ndarray) -> tuple[dict, dict]:
        """
        (H, W) uint8 image -> (dict of blob arrays, summary dict). Rows may be strided.
        """
    def reset(self) -> None:
        ...
class AngleStatus:
    """
    Members:

      OK

      NO_SAMPLES

      BEFORE_SAMPLES

      AFTER_SAMPLES

      GAP

      NOT_FINITE
    """
    AFTER_SAMPLES: typing.ClassVar[AngleStatus]
    BEFORE_SAMPLES: typing.ClassVar[AngleStatus]
    GAP: typing.ClassVar[AngleStatus]
    NOT_FINITE: typing.ClassVar[AngleStatus]
    NO_SAMPLES: typing.ClassVar[AngleStatus]
    OK: typing.ClassVar[AngleStatus]
    __members__: typing.ClassVar[dict[str, AngleStatus]]
    @typing.overload
    def __eq__(self, other: AngleStatus) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: AngleStatus) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class EncoderTrack:
    def __init__(self, timestamps_ns: typing.Annotated[numpy.typing.NDArray[numpy.int64], "[m, 1]"], pan_rad: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"], tilt_rad: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]) -> None:
        ...
    def __len__(self) -> int:
        ...
    def at(self, t_ns: typing.SupportsInt | typing.SupportsIndex, max_gap_ns: typing.SupportsInt | typing.SupportsIndex = 20000000, max_extrapolation_ns: typing.SupportsInt | typing.SupportsIndex = 2000000) -> tuple[AngleStatus, float, float]:
        """
        (status, pan_rad, tilt_rad) at time t_ns (linear interpolation).
        """
class ReconstructOptions:
    @typing.overload
    def __init__(self, data: dict[str, typing.Any]) -> None:
        ...
    @typing.overload
    def __init__(self, **fields: typing.Any) -> None:
        ...
    @staticmethod
    def from_dict(data: dict[str, typing.Any] | None, section: str = "", base: ReconstructOptions | None = None) -> ReconstructOptions:
        ...
    def todict(self) -> dict[str, typing.Any]:
        ...
    @staticmethod
    def fields() -> dict[str, str]:
        ...
    def check(self) -> None:
        ...
    @property
    def consistency_px(self) -> float:
        ...
    @consistency_px.setter
    def consistency_px(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def expected_residual_px(self) -> float:
        ...
    @expected_residual_px.setter
    def expected_residual_px(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def gate_mm(self) -> float:
        ...
    @gate_mm.setter
    def gate_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_depth_mm(self) -> float:
        ...
    @max_depth_mm.setter
    def max_depth_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_iterations(self) -> int:
        ...
    @max_iterations.setter
    def max_iterations(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_residual_px(self) -> float:
        ...
    @max_residual_px.setter
    def max_residual_px(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_unexplained_views(self) -> int:
        ...
    @max_unexplained_views.setter
    def max_unexplained_views(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def merged_weight(self) -> float:
        ...
    @merged_weight.setter
    def merged_weight(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_depth_mm(self) -> float:
        ...
    @min_depth_mm.setter
    def min_depth_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_ray_angle_rad(self) -> float:
        ...
    @min_ray_angle_rad.setter
    def min_ray_angle_rad(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_views(self) -> int:
        ...
    @min_views.setter
    def min_views(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def visibility_margin_px(self) -> float:
        ...
    @visibility_margin_px.setter
    def visibility_margin_px(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class Reconstructor:
    def __init__(self, cameras: collections.abc.Sequence[Camera], options: ReconstructOptions = ...) -> None:
        ...
    def reconstruct(self, frame_index: typing.SupportsInt | typing.SupportsIndex, timestamp_ns: typing.SupportsInt | typing.SupportsIndex, cameras: list) -> dict:
        """
        cameras: list of (camera_index, pan_rad, tilt_rad, centroids (N, 2)[, flags (N)]).
        """
    def triangulate_known(self, frame_index: typing.SupportsInt | typing.SupportsIndex, timestamp_ns: typing.SupportsInt | typing.SupportsIndex, cameras: list, tracks: collections.abc.Sequence[collections.abc.Sequence[tuple[typing.SupportsInt | typing.SupportsIndex, typing.SupportsInt | typing.SupportsIndex]]]) -> dict:
        """
        Oracle: triangulate given correspondences; tracks[i] = [(entry, centroid), ...]. Row i of the result is track i (NaN if < 2 valid views).
        """
    @property
    def num_cameras(self) -> int:
        ...
    @property
    def options(self) -> ReconstructOptions:
        ...
class PartModel:
    name: str
    def __init__(self) -> None:
        ...
    @property
    def local_mm(self) -> numpy.typing.NDArray[numpy.float64]:
        ...
    @local_mm.setter
    def local_mm(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def marker_seen(self) -> list[float]:
        ...
    @marker_seen.setter
    def marker_seen(self, arg0: collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex]) -> None:
        ...
    @property
    def marker_sigma_mm(self) -> list[float]:
        ...
    @marker_sigma_mm.setter
    def marker_sigma_mm(self, arg0: collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex]) -> None:
        ...
    @property
    def marker_tolerance_mm(self) -> list[float]:
        ...
    @marker_tolerance_mm.setter
    def marker_tolerance_mm(self, arg0: collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex]) -> None:
        ...
    @property
    def markers(self) -> list[int]:
        ...
    @markers.setter
    def markers(self, arg0: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex]) -> None:
        ...
    @property
    def tolerance_mm(self) -> float:
        ...
    @tolerance_mm.setter
    def tolerance_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def up_kappa(self) -> float:
        ...
    @up_kappa.setter
    def up_kappa(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def up_local(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @up_local.setter
    def up_local(self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"]) -> None:
        ...
class LinkBand:
    @typing.overload
    def __init__(self) -> None:
        ...
    @typing.overload
    def __init__(self, arg0: typing.SupportsInt | typing.SupportsIndex, arg1: typing.SupportsInt | typing.SupportsIndex, arg2: typing.SupportsFloat | typing.SupportsIndex, arg3: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def marker_a(self) -> int:
        ...
    @marker_a.setter
    def marker_a(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def marker_b(self) -> int:
        ...
    @marker_b.setter
    def marker_b(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_mm(self) -> float:
        ...
    @max_mm.setter
    def max_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_mm(self) -> float:
        ...
    @min_mm.setter
    def min_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class LinkJoint:
    @typing.overload
    def __init__(self) -> None:
        ...
    @typing.overload
    def __init__(self, local_a: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"], local_b: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"], tolerance_mm: typing.SupportsFloat | typing.SupportsIndex, sigma_mm: typing.SupportsFloat | typing.SupportsIndex = 0.0) -> None:
        ...
    @property
    def local_a(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @local_a.setter
    def local_a(self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"]) -> None:
        ...
    @property
    def local_b(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @local_b.setter
    def local_b(self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"]) -> None:
        ...
    @property
    def sigma_mm(self) -> float:
        ...
    @sigma_mm.setter
    def sigma_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def tolerance_mm(self) -> float:
        ...
    @tolerance_mm.setter
    def tolerance_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class LinkModel:
    def __init__(self) -> None:
        ...
    @property
    def bands(self) -> list[LinkBand]:
        ...
    @bands.setter
    def bands(self, arg0: collections.abc.Sequence[LinkBand]) -> None:
        ...
    @property
    def joints(self) -> list[LinkJoint]:
        ...
    @joints.setter
    def joints(self, arg0: collections.abc.Sequence[LinkJoint]) -> None:
        ...
    @property
    def part_a(self) -> int:
        ...
    @part_a.setter
    def part_a(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def part_b(self) -> int:
        ...
    @part_b.setter
    def part_b(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def rel_kappa(self) -> float:
        ...
    @rel_kappa.setter
    def rel_kappa(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def rel_rotation(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 1]"]:
        ...
    @rel_rotation.setter
    def rel_rotation(self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[4, 1]"]) -> None:
        ...
class ExtraBand:
    @typing.overload
    def __init__(self) -> None:
        ...
    @typing.overload
    def __init__(self, arg0: typing.SupportsInt | typing.SupportsIndex, arg1: typing.SupportsInt | typing.SupportsIndex, arg2: typing.SupportsFloat | typing.SupportsIndex, arg3: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def marker(self) -> int:
        ...
    @marker.setter
    def marker(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_mm(self) -> float:
        ...
    @max_mm.setter
    def max_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_mm(self) -> float:
        ...
    @min_mm.setter
    def min_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def part(self) -> int:
        ...
    @part.setter
    def part(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
class ExtraModel:
    def __init__(self) -> None:
        ...
    @property
    def bands(self) -> list[ExtraBand]:
        ...
    @bands.setter
    def bands(self, arg0: collections.abc.Sequence[ExtraBand]) -> None:
        ...
    @property
    def marker(self) -> int:
        ...
    @marker.setter
    def marker(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
class BodyModelData:
    def __init__(self) -> None:
        ...
    def check(self) -> None:
        ...
    def is_valid(self) -> tuple[bool, str]:
        ...
    @property
    def extras(self) -> list[ExtraModel]:
        ...
    @extras.setter
    def extras(self, arg0: collections.abc.Sequence[ExtraModel]) -> None:
        ...
    @property
    def links(self) -> list[LinkModel]:
        ...
    @links.setter
    def links(self, arg0: collections.abc.Sequence[LinkModel]) -> None:
        ...
    @property
    def marker_names(self) -> list[str]:
        ...
    @marker_names.setter
    def marker_names(self, arg0: collections.abc.Sequence[str]) -> None:
        ...
    @property
    def parts(self) -> list[PartModel]:
        ...
    @parts.setter
    def parts(self, arg0: collections.abc.Sequence[PartModel]) -> None:
        ...
    @property
    def up(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @up.setter
    def up(self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"]) -> None:
        ...
class LabelMethod:
    """
    Members:

      FAST

      REFERENCE
    """
    FAST: typing.ClassVar[LabelMethod]
    REFERENCE: typing.ClassVar[LabelMethod]
    __members__: typing.ClassVar[dict[str, LabelMethod]]
    @typing.overload
    def __eq__(self, other: LabelMethod) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: LabelMethod) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class LabelerOptions:
    all_triangles: bool
    bidirectional: bool
    chain_evidence: bool
    continuity: bool
    continuity_across_parts: bool
    continuity_anchored: bool
    method: LabelMethod
    partial_at_joints: bool
    partial_neighbours: bool
    predict_motion: bool
    share_searches: bool
    use_prior: bool
    @typing.overload
    def __init__(self, data: dict[str, typing.Any]) -> None:
        ...
    @typing.overload
    def __init__(self, **fields: typing.Any) -> None:
        ...
    @staticmethod
    def from_dict(data: dict[str, typing.Any] | None, section: str = "", base: LabelerOptions | None = None) -> LabelerOptions:
        ...
    def todict(self) -> dict[str, typing.Any]:
        ...
    @staticmethod
    def fields() -> dict[str, str]:
        ...
    def check(self) -> None:
        ...
    @property
    def adapt_frames(self) -> float:
        ...
    @adapt_frames.setter
    def adapt_frames(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def adapt_part_factor(self) -> float:
        ...
    @adapt_part_factor.setter
    def adapt_part_factor(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def ambiguity_margin(self) -> float:
        ...
    @ambiguity_margin.setter
    def ambiguity_margin(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def confirm_factor(self) -> float:
        ...
    @confirm_factor.setter
    def confirm_factor(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def continuity_coast_frames(self) -> int:
        ...
    @continuity_coast_frames.setter
    def continuity_coast_frames(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def extra_min_bands(self) -> int:
        ...
    @extra_min_bands.setter
    def extra_min_bands(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def isolated_max_rms(self) -> float:
        ...
    @isolated_max_rms.setter
    def isolated_max_rms(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def isolated_max_rms_mm(self) -> float:
        ...
    @isolated_max_rms_mm.setter
    def isolated_max_rms_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def isolated_min_found(self) -> int:
        ...
    @isolated_min_found.setter
    def isolated_min_found(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def isolated_supported_max_rms_mm(self) -> float:
        ...
    @isolated_supported_max_rms_mm.setter
    def isolated_supported_max_rms_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_candidates(self) -> int:
        ...
    @max_candidates.setter
    def max_candidates(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_nodes(self) -> int:
        ...
    @max_nodes.setter
    def max_nodes(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_triangles(self) -> int:
        ...
    @max_triangles.setter
    def max_triangles(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def min_found(self) -> int:
        ...
    @min_found.setter
    def min_found(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def num_threads(self) -> int:
        ...
    @num_threads.setter
    def num_threads(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def parallel_min_us(self) -> float:
        ...
    @parallel_min_us.setter
    def parallel_min_us(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def pool_spin_us(self) -> float:
        ...
    @pool_spin_us.setter
    def pool_spin_us(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def pose_prior_weight(self) -> float:
        ...
    @pose_prior_weight.setter
    def pose_prior_weight(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def prior_chunk(self) -> int:
        ...
    @prior_chunk.setter
    def prior_chunk(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def track_coast_frames(self) -> int:
        ...
    @track_coast_frames.setter
    def track_coast_frames(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def track_radius_mm(self) -> float:
        ...
    @track_radius_mm.setter
    def track_radius_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def track_tolerance_factor(self) -> float:
        ...
    @track_tolerance_factor.setter
    def track_tolerance_factor(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def widen_factor(self) -> float:
        ...
    @widen_factor.setter
    def widen_factor(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class PartResult:
    @property
    def continued(self) -> bool:
        ...
    @property
    def found(self) -> bool:
        ...
    @property
    def frames_lost(self) -> int:
        ...
    @property
    def has_motion(self) -> bool:
        ...
    @property
    def isolated(self) -> bool:
        ...
    @property
    def motion_rotation(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 3]"]:
        ...
    @property
    def motion_translation(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @property
    def num_ambiguous(self) -> int:
        ...
    @property
    def num_candidates(self) -> int:
        ...
    @property
    def num_found(self) -> int:
        ...
    @property
    def partly_seen_neighbour(self) -> bool:
        ...
    @property
    def predicted_rotation(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 3]"]:
        ...
    @property
    def predicted_translation(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @property
    def rms_mm(self) -> float:
        ...
    @property
    def rotation(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 3]"]:
        ...
    @property
    def trackable(self) -> bool:
        ...
    @property
    def tracked(self) -> bool:
        ...
    @property
    def translation(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @property
    def triangle_hits(self) -> int:
        ...
    @property
    def widened(self) -> bool:
        ...
class LabelResult:
    @property
    def assignment(self) -> numpy.typing.NDArray[numpy.int32]:
        ...
    @property
    def estimated_markers(self) -> numpy.typing.NDArray[numpy.int32]:
        ...
    @property
    def estimated_positions(self) -> numpy.typing.NDArray[numpy.float64]:
        ...
    @property
    def nodes(self) -> int:
        ...
    @property
    def parallel_parts(self) -> bool:
        ...
    @property
    def parts(self) -> list[PartResult]:
        ...
    @property
    def search_complete(self) -> bool:
        ...
    @property
    def time_us(self) -> float:
        ...
    @property
    def used_prior(self) -> bool:
        ...
class Labeler:
    def __init__(self, model: BodyModelData, options: LabelerOptions) -> None:
        ...
    def label(self, points: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], prior: LabelResult = None) -> LabelResult:
        ...
    def label_batch(self, frames: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> list[LabelResult]:
        ...
    def last_candidates(self) -> list:
        """
        Diagnostics: per part, the candidates (rows, num_found, rms_mm, score) of the last label() call.
        """
    @property
    def options(self) -> LabelerOptions:
        ...
class ArticulatedBody:
    @staticmethod
    def full_body_48(seed: typing.SupportsInt | typing.SupportsIndex) -> ArticulatedBody:
        ...
    @staticmethod
    def table3(seed: typing.SupportsInt | typing.SupportsIndex) -> ArticulatedBody:
        ...
    def motion(self, t: typing.SupportsFloat | typing.SupportsIndex, seed: typing.SupportsInt | typing.SupportsIndex, dropout: typing.SupportsFloat | typing.SupportsIndex = 0.0, ghosts: typing.SupportsInt | typing.SupportsIndex = 0, noise_mm: typing.SupportsFloat | typing.SupportsIndex = 0.0) -> tuple:
        ...
    def sample(self, seed: typing.SupportsInt | typing.SupportsIndex, dropout: typing.SupportsFloat | typing.SupportsIndex = 0.0, ghosts: typing.SupportsInt | typing.SupportsIndex = 0, noise_mm: typing.SupportsFloat | typing.SupportsIndex = 0.0) -> tuple:
        ...
    @property
    def model(self) -> BodyModelData:
        ...
class CalibStatus:
    """
    Members:

      SUCCESS

      INVALID_INPUT

      TOO_FEW_OBSERVATIONS

      UNOBSERVABLE

      TOO_MANY_OUTLIERS

      NOT_CONVERGED
    """
    INVALID_INPUT: typing.ClassVar[CalibStatus]
    NOT_CONVERGED: typing.ClassVar[CalibStatus]
    SUCCESS: typing.ClassVar[CalibStatus]
    TOO_FEW_OBSERVATIONS: typing.ClassVar[CalibStatus]
    TOO_MANY_OUTLIERS: typing.ClassVar[CalibStatus]
    UNOBSERVABLE: typing.ClassVar[CalibStatus]
    __members__: typing.ClassVar[dict[str, CalibStatus]]
    @typing.overload
    def __eq__(self, other: CalibStatus) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: CalibStatus) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class RobustLoss:
    """
    Members:

      NONE

      HUBER

      CAUCHY
    """
    CAUCHY: typing.ClassVar[RobustLoss]
    HUBER: typing.ClassVar[RobustLoss]
    NONE: typing.ClassVar[RobustLoss]
    __members__: typing.ClassVar[dict[str, RobustLoss]]
    @typing.overload
    def __eq__(self, other: RobustLoss) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: RobustLoss) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class CalibrationFrame:
    def __init__(self, marker_ids: typing.Annotated[numpy.typing.ArrayLike, numpy.int64, "[m, 1]"], points_in_world: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 3]"]) -> None:
        ...
    def index_of(self, marker_id: typing.SupportsInt | typing.SupportsIndex) -> int:
        ...
    @property
    def marker_ids(self) -> list[int]:
        ...
    @property
    def num_markers(self) -> int:
        ...
    @property
    def points_in_world(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 3]"]:
        ...
class PanTiltCalibrationOptions:
    compute_covariance: bool
    estimate_radial_distortion: bool
    estimate_tangential_distortion: bool
    robust_loss: RobustLoss
    share_orientation_poses: bool
    def __init__(self) -> None:
        ...
    def check(self) -> tuple[bool, str]:
        ...
    @property
    def coarse_loss_scale_px(self) -> float:
        ...
    @coarse_loss_scale_px.setter
    def coarse_loss_scale_px(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def function_tolerance(self) -> float:
        ...
    @function_tolerance.setter
    def function_tolerance(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def gradient_tolerance(self) -> float:
        ...
    @gradient_tolerance.setter
    def gradient_tolerance(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def loss_scale_px(self) -> float:
        ...
    @loss_scale_px.setter
    def loss_scale_px(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_alpha_change_fraction(self) -> float:
        ...
    @max_alpha_change_fraction.setter
    def max_alpha_change_fraction(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_num_iterations(self) -> int:
        ...
    @max_num_iterations.setter
    def max_num_iterations(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_outlier_fraction(self) -> float:
        ...
    @max_outlier_fraction.setter
    def max_outlier_fraction(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_sigma_alpha_px(self) -> float:
        ...
    @max_sigma_alpha_px.setter
    def max_sigma_alpha_px(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_sigma_mm(self) -> float:
        ...
    @max_sigma_mm.setter
    def max_sigma_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_sigma_rad(self) -> float:
        ...
    @max_sigma_rad.setter
    def max_sigma_rad(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_joint_span_rad(self) -> float:
        ...
    @min_joint_span_rad.setter
    def min_joint_span_rad(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_markers(self) -> int:
        ...
    @min_markers.setter
    def min_markers(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def min_observations(self) -> int:
        ...
    @min_observations.setter
    def min_observations(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def min_orientations(self) -> int:
        ...
    @min_orientations.setter
    def min_orientations(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def min_relative_singular_value(self) -> float:
        ...
    @min_relative_singular_value.setter
    def min_relative_singular_value(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def num_threads(self) -> int:
        ...
    @num_threads.setter
    def num_threads(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def outlier_threshold_px(self) -> float:
        ...
    @outlier_threshold_px.setter
    def outlier_threshold_px(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def parameter_tolerance(self) -> float:
        ...
    @parameter_tolerance.setter
    def parameter_tolerance(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class JointCalibrationOptions:
    camera: PanTiltCalibrationOptions
    def __init__(self) -> None:
        ...
    @property
    def marker_prior_sigma_mm(self) -> float:
        ...
    @marker_prior_sigma_mm.setter
    def marker_prior_sigma_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class ParameterEstimate:
    def __repr__(self) -> str:
        ...
    @property
    def fixed(self) -> bool:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def note(self) -> str:
        ...
    @property
    def sigma(self) -> float:
        ...
    @property
    def unit(self) -> str:
        ...
    @property
    def value(self) -> float:
        ...
class PanTiltCalibrationSummary:
    def is_valid(self) -> tuple[bool, str]:
        ...
    def to_camera(self) -> Camera:
        ...
    @property
    def camera_id(self) -> str:
        ...
    @property
    def cost_per_iteration(self) -> list[float]:
        ...
    @property
    def covariance(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        ...
    @property
    def first_fine_iteration(self) -> int:
        ...
    @property
    def head(self) -> PanTiltHead:
        ...
    @property
    def initial_rms_px(self) -> float:
        ...
    @property
    def inlier(self) -> typing.Annotated[numpy.typing.NDArray[numpy.bool], "[m, 1]"]:
        ...
    @property
    def intrinsics(self) -> Intrinsics:
        ...
    @property
    def iterations(self) -> int:
        ...
    @property
    def max_residual_px(self) -> float:
        ...
    @property
    def message(self) -> str:
        ...
    @property
    def num_inliers(self) -> int:
        ...
    @property
    def num_markers(self) -> int:
        ...
    @property
    def num_observations(self) -> int:
        ...
    @property
    def num_orientations(self) -> int:
        ...
    @property
    def parameters(self) -> list[ParameterEstimate]:
        ...
    @property
    def residuals_px(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 2]"]:
        ...
    @property
    def rms_per_iteration_px(self) -> list[float]:
        ...
    @property
    def rms_px(self) -> float:
        ...
    @property
    def sigma0_px(self) -> float:
        ...
    @property
    def solve_time_s(self) -> float:
        ...
    @property
    def status(self) -> CalibStatus:
        ...
    @property
    def unobservable(self) -> list[str]:
        ...
    @property
    def warnings(self) -> list[str]:
        ...
class JointCalibrationSummary:
    def is_valid(self) -> tuple[bool, str]:
        ...
    @property
    def cameras(self) -> list[PanTiltCalibrationSummary]:
        ...
    @property
    def iterations(self) -> int:
        ...
    @property
    def marker_shift_mm(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        ...
    @property
    def message(self) -> str:
        ...
    @property
    def refined_frame(self) -> CalibrationFrame:
        ...
    @property
    def rms_px(self) -> float:
        ...
    @property
    def solve_time_s(self) -> float:
        ...
    @property
    def status(self) -> CalibStatus:
        ...
class RegisterTable:
    """
    Members:

      HOLDING

      INPUT
    """
    HOLDING: typing.ClassVar[RegisterTable]
    INPUT: typing.ClassVar[RegisterTable]
    __members__: typing.ClassVar[dict[str, RegisterTable]]
    @typing.overload
    def __eq__(self, other: RegisterTable) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: RegisterTable) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class WordOrder:
    """
    Members:

      HIGH_FIRST

      LOW_FIRST
    """
    HIGH_FIRST: typing.ClassVar[WordOrder]
    LOW_FIRST: typing.ClassVar[WordOrder]
    __members__: typing.ClassVar[dict[str, WordOrder]]
    @typing.overload
    def __eq__(self, other: WordOrder) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: WordOrder) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class ModbusProtocol:
    """
    Members:

      TCP

      RTU
    """
    RTU: typing.ClassVar[ModbusProtocol]
    TCP: typing.ClassVar[ModbusProtocol]
    __members__: typing.ClassVar[dict[str, ModbusProtocol]]
    @typing.overload
    def __eq__(self, other: ModbusProtocol) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: ModbusProtocol) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class Axis:
    """
    Members:

      PAN

      TILT
    """
    PAN: typing.ClassVar[Axis]
    TILT: typing.ClassVar[Axis]
    __members__: typing.ClassVar[dict[str, Axis]]
    @typing.overload
    def __eq__(self, other: Axis) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: Axis) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class HwStatusCode:
    """
    Members:

      OK

      TIMEOUT

      CONNECTION

      EXCEPTION

      OUT_OF_RANGE

      INVALID_ARGUMENT

      IO
    """
    CONNECTION: typing.ClassVar[HwStatusCode]
    EXCEPTION: typing.ClassVar[HwStatusCode]
    INVALID_ARGUMENT: typing.ClassVar[HwStatusCode]
    IO: typing.ClassVar[HwStatusCode]
    OK: typing.ClassVar[HwStatusCode]
    OUT_OF_RANGE: typing.ClassVar[HwStatusCode]
    TIMEOUT: typing.ClassVar[HwStatusCode]
    __members__: typing.ClassVar[dict[str, HwStatusCode]]
    @typing.overload
    def __eq__(self, other: HwStatusCode) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: HwStatusCode) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class HeadState:
    """
    Members:

      IDLE

      OK

      UNKNOWN

      RECONNECTING

      SHUTDOWN
    """
    IDLE: typing.ClassVar[HeadState]
    OK: typing.ClassVar[HeadState]
    RECONNECTING: typing.ClassVar[HeadState]
    SHUTDOWN: typing.ClassVar[HeadState]
    UNKNOWN: typing.ClassVar[HeadState]
    __members__: typing.ClassVar[dict[str, HeadState]]
    @typing.overload
    def __eq__(self, other: HeadState) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: HeadState) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class DriveState:
    """
    What a head's driver reports about its servo

    Members:

      OK

      DISABLED

      ALARM

      NOT_FOLLOWING
    """
    ALARM: typing.ClassVar[DriveState]
    DISABLED: typing.ClassVar[DriveState]
    NOT_FOLLOWING: typing.ClassVar[DriveState]
    OK: typing.ClassVar[DriveState]
    __members__: typing.ClassVar[dict[str, DriveState]]
    @typing.overload
    def __eq__(self, other: DriveState) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: DriveState) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class ServerFault:
    """
    Members:

      NONE

      SILENT

      EXCEPTION

      DISCONNECT

      OUT_OF_RANGE
    """
    DISCONNECT: typing.ClassVar[ServerFault]
    EXCEPTION: typing.ClassVar[ServerFault]
    NONE: typing.ClassVar[ServerFault]
    OUT_OF_RANGE: typing.ClassVar[ServerFault]
    SILENT: typing.ClassVar[ServerFault]
    __members__: typing.ClassVar[dict[str, ServerFault]]
    @typing.overload
    def __eq__(self, other: ServerFault) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: ServerFault) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class InterpolationFlag:
    """
    Members:

      OK

      EXTRAPOLATED

      GAP

      OUT_OF_RANGE

      EMPTY
    """
    EMPTY: typing.ClassVar[InterpolationFlag]
    EXTRAPOLATED: typing.ClassVar[InterpolationFlag]
    GAP: typing.ClassVar[InterpolationFlag]
    OK: typing.ClassVar[InterpolationFlag]
    OUT_OF_RANGE: typing.ClassVar[InterpolationFlag]
    __members__: typing.ClassVar[dict[str, InterpolationFlag]]
    @typing.overload
    def __eq__(self, other: InterpolationFlag) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: InterpolationFlag) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class TrackMode:
    """
    Members:

      TRACKING

      HOLDING

      SEARCHING
    """
    HOLDING: typing.ClassVar[TrackMode]
    SEARCHING: typing.ClassVar[TrackMode]
    TRACKING: typing.ClassVar[TrackMode]
    __members__: typing.ClassVar[dict[str, TrackMode]]
    @typing.overload
    def __eq__(self, other: TrackMode) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: TrackMode) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class RegisterField:
    """
    One quantity in a driver's register space
    """
    is_signed: bool
    table: RegisterTable
    word_order: WordOrder
    def __init__(self) -> None:
        ...
    def decode(self, arg0: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex]) -> int:
        ...
    def encode(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> list[int]:
        ...
    def from_counts(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> float:
        ...
    def to_counts(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> typing.Any:
        ...
    @property
    def address(self) -> int:
        ...
    @address.setter
    def address(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def num_words(self) -> int:
        ...
    @num_words.setter
    def num_words(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def offset(self) -> float:
        ...
    @offset.setter
    def offset(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def present(self) -> bool:
        ...
    @property
    def scale(self) -> float:
        ...
    @scale.setter
    def scale(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class RegisterMap:
    """
    A motor driver's register map (see register_map.h)
    """
    actual_position: RegisterField
    actual_velocity: RegisterField
    alarm: RegisterField
    control: RegisterField
    status: RegisterField
    target_position: RegisterField
    target_velocity: RegisterField
    timestamp: RegisterField
    @staticmethod
    def default() -> RegisterMap:
        ...
    def __init__(self) -> None:
        ...
    def check(self) -> None:
        ...
    @property
    def control_disable(self) -> int:
        ...
    @control_disable.setter
    def control_disable(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def control_enable(self) -> int:
        ...
    @control_enable.setter
    def control_enable(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def control_home(self) -> int:
        ...
    @control_home.setter
    def control_home(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_position_rad(self) -> float:
        ...
    @max_position_rad.setter
    def max_position_rad(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_position_rad(self) -> float:
        ...
    @min_position_rad.setter
    def min_position_rad(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def status_alarm_bit(self) -> int:
        ...
    @status_alarm_bit.setter
    def status_alarm_bit(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def status_enabled_bit(self) -> int:
        ...
    @status_enabled_bit.setter
    def status_enabled_bit(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def status_homed_bit(self) -> int:
        ...
    @status_homed_bit.setter
    def status_homed_bit(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def status_moving_bit(self) -> int:
        ...
    @status_moving_bit.setter
    def status_moving_bit(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
class HwStatus:
    def __bool__(self) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    @property
    def code(self) -> HwStatusCode:
        ...
    @property
    def message(self) -> str:
        ...
    @property
    def ok(self) -> bool:
        ...
class DriverOptions:
    """
    Transport and unit ids of one motor driver
    """
    host: str
    name: str
    parity: str
    protocol: ModbusProtocol
    serial_device: str
    def __init__(self) -> None:
        ...
    def check(self) -> None:
        ...
    def endpoint(self) -> str:
        ...
    @property
    def baud(self) -> int:
        ...
    @baud.setter
    def baud(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def data_bits(self) -> int:
        ...
    @data_bits.setter
    def data_bits(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def pan_unit(self) -> int:
        ...
    @pan_unit.setter
    def pan_unit(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def port(self) -> int:
        ...
    @port.setter
    def port(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def response_timeout_ms(self) -> float:
        ...
    @response_timeout_ms.setter
    def response_timeout_ms(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def retries(self) -> int:
        ...
    @retries.setter
    def retries(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def stop_bits(self) -> int:
        ...
    @stop_bits.setter
    def stop_bits(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def tilt_unit(self) -> int:
        ...
    @tilt_unit.setter
    def tilt_unit(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
class LatchReading:
    """The encoder value a driver's position latch captured (RegisterMap latch fields)."""

    @property
    def stored(self) -> bool: ...
    @property
    def position_counts(self) -> int: ...
    @property
    def position_rad(self) -> float: ...
    @property
    def has_count(self) -> bool: ...
    @property
    def count(self) -> int: ...
    @property
    def host_timestamp_ns(self) -> int: ...

class AxisReading:
    @property
    def alarm(self) -> bool:
        ...
    @property
    def alarm_code(self) -> int:
        ...
    @property
    def driver_timestamp_ns(self) -> int:
        ...
    @property
    def enabled(self) -> bool:
        ...
    @property
    def has_driver_timestamp(self) -> bool:
        ...
    @property
    def has_velocity(self) -> bool:
        ...
    @property
    def homed(self) -> bool:
        ...
    @property
    def host_timestamp_ns(self) -> int:
        ...
    @property
    def moving(self) -> bool:
        ...
    @property
    def position_counts(self) -> int:
        ...
    @property
    def position_rad(self) -> float:
        ...
    @property
    def request_duration_ns(self) -> int:
        ...
    @property
    def status_word(self) -> int:
        ...
    @property
    def velocity_rad_s(self) -> float:
        ...
class DriverClient:
    """
    Modbus TCP / RTU client of one pan-tilt driver
    """
    def __init__(self, options: DriverOptions, register_map: RegisterMap) -> None:
        ...
    def close(self) -> None:
        ...
    def connect(self) -> HwStatus:
        ...
    def home(self, axis: Axis) -> HwStatus:
        ...
    def arm_latch(self, axis: Axis, continuous: bool = False) -> HwStatus: ...
    def read_latch(self, axis: Axis) -> tuple[HwStatus, LatchReading]: ...
    def read_axis(self, axis: Axis) -> tuple[HwStatus, AxisReading]:
        """
        -> (HwStatus, AxisReading)
        """
    def set_enabled(self, axis: Axis, enabled: bool) -> HwStatus:
        ...
    def write_target(self, axis: Axis, position_rad: typing.SupportsFloat | typing.SupportsIndex) -> HwStatus:
        ...
    def write_target_velocity(self, axis: Axis, velocity_rad_s: typing.SupportsFloat | typing.SupportsIndex) -> HwStatus:
        ...
    @property
    def connected(self) -> bool:
        ...
    @property
    def num_failures(self) -> int:
        ...
    @property
    def num_requests(self) -> int:
        ...
    @property
    def options(self) -> DriverOptions:
        ...
    @property
    def register_map(self) -> RegisterMap:
        ...
class SimDriverServerOptions:
    host: str
    pan_motor: MotorAxisOptions
    realtime: bool
    start_enabled: bool
    tilt_motor: MotorAxisOptions
    def __init__(self) -> None:
        ...
    @property
    def home_pan_rad(self) -> float:
        ...
    @home_pan_rad.setter
    def home_pan_rad(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def home_tilt_rad(self) -> float:
        ...
    @home_tilt_rad.setter
    def home_tilt_rad(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def initial_pan_rad(self) -> float:
        ...
    @initial_pan_rad.setter
    def initial_pan_rad(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def initial_tilt_rad(self) -> float:
        ...
    @initial_tilt_rad.setter
    def initial_tilt_rad(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def pan_unit(self) -> int:
        ...
    @pan_unit.setter
    def pan_unit(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def port(self) -> int:
        ...
    @port.setter
    def port(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def tilt_unit(self) -> int:
        ...
    @tilt_unit.setter
    def tilt_unit(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
class SimDriverServer:
    """
    The simulated motor model behind a real Modbus TCP server on loopback
    """
    fault: ServerFault
    def __init__(self, options: SimDriverServerOptions, register_map: RegisterMap) -> None:
        ...
    def advance_to(self, t_ns: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def alarm_code(self, axis: Axis) -> int:
        ...
    def clear_alarm(self, axis: Axis) -> None:
        ...
    def enabled(self, axis: Axis) -> bool:
        ...
    def reset(self, boot_ms: typing.SupportsFloat | typing.SupportsIndex = 0.0) -> None:
        """
        The driver resets: connections dropped, refused for boot_ms, clock from 0, servos off
        """
    def set_alarm(self, axis: Axis, code: typing.SupportsInt | typing.SupportsIndex) -> None:
        """
        An alarm (code 1..65535) on one axis: servo off, enable refused until clear_alarm
        """
    def set_stuck(self, axis: Axis, stuck: bool) -> None:
        """
        The axis no longer moves (servo on): a jam, a load beyond the drive's torque
        """
    def start(self) -> HwStatus:
        ...
    def stop(self) -> None:
        ...
    def stuck(self, axis: Axis) -> bool:
        ...
    def target_rad(self, axis: Axis) -> float:
        ...
    def true_angle_rad(self, axis: Axis) -> float:
        ...
    @property
    def now_ns(self) -> int:
        ...
    @property
    def num_requests(self) -> int:
        ...
    @property
    def num_resets(self) -> int:
        ...
    @property
    def port(self) -> int:
        ...
    @property
    def running(self) -> bool:
        ...
class HeadSample:
    has_driver_timestamp: bool
    def __init__(self) -> None:
        ...
    @property
    def driver_timestamp_ns(self) -> int:
        ...
    @driver_timestamp_ns.setter
    def driver_timestamp_ns(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def pan_alarm(self) -> int:
        ...
    @pan_alarm.setter
    def pan_alarm(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def pan_rad(self) -> float:
        ...
    @pan_rad.setter
    def pan_rad(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def pan_status(self) -> int:
        ...
    @pan_status.setter
    def pan_status(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def pan_velocity_rad_s(self) -> float:
        ...
    @pan_velocity_rad_s.setter
    def pan_velocity_rad_s(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def tilt_alarm(self) -> int:
        ...
    @tilt_alarm.setter
    def tilt_alarm(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def tilt_rad(self) -> float:
        ...
    @tilt_rad.setter
    def tilt_rad(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def tilt_status(self) -> int:
        ...
    @tilt_status.setter
    def tilt_status(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def tilt_velocity_rad_s(self) -> float:
        ...
    @tilt_velocity_rad_s.setter
    def tilt_velocity_rad_s(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def timestamp_ns(self) -> int:
        ...
    @timestamp_ns.setter
    def timestamp_ns(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
class InterpolationOptions:
    def __init__(self) -> None:
        ...
    @property
    def max_extrapolation_ns(self) -> int:
        ...
    @max_extrapolation_ns.setter
    def max_extrapolation_ns(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_gap_ns(self) -> int:
        ...
    @max_gap_ns.setter
    def max_gap_ns(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
class InterpolatedAngles:
    @property
    def flag(self) -> InterpolationFlag:
        ...
    @property
    def pan_rad(self) -> float:
        ...
    @property
    def tilt_rad(self) -> float:
        ...
    @property
    def usable(self) -> bool:
        ...
class DriverClockSync:
    """
    Maps a driver's latch clock onto the host steady clock (min round trip)
    """
    def __init__(self, wrap_ns: typing.SupportsInt | typing.SupportsIndex, window: typing.SupportsInt | typing.SupportsIndex = 256) -> None:
        ...
    def add(self, host_midpoint_ns: typing.SupportsInt | typing.SupportsIndex, round_trip_ns: typing.SupportsInt | typing.SupportsIndex, driver_raw_ns: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def to_host(self, driver_raw_ns: typing.SupportsInt | typing.SupportsIndex) -> int:
        ...
    @property
    def offset_ns(self) -> int:
        ...
    @property
    def ready(self) -> bool:
        ...
    @property
    def uncertainty_ns(self) -> int:
        ...
class HeadLinkOptions:
    enable_on_connect: bool
    home_on_connect: bool
    stamp_with_poll_time: bool
    use_driver_clock: bool
    def __init__(self) -> None:
        ...
    def check(self) -> None:
        ...
    @property
    def backoff_factor(self) -> float:
        ...
    @backoff_factor.setter
    def backoff_factor(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def backoff_initial_ms(self) -> float:
        ...
    @backoff_initial_ms.setter
    def backoff_initial_ms(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def backoff_max_ms(self) -> float:
        ...
    @backoff_max_ms.setter
    def backoff_max_ms(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def clock_sync_window(self) -> int:
        ...
    @clock_sync_window.setter
    def clock_sync_window(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def enable_settle_ms(self) -> float:
        ...
    @enable_settle_ms.setter
    def enable_settle_ms(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def history_size(self) -> int:
        ...
    @history_size.setter
    def history_size(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_following_error_rad(self) -> float:
        ...
    @max_following_error_rad.setter
    def max_following_error_rad(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_pan_rad(self) -> float:
        ...
    @max_pan_rad.setter
    def max_pan_rad(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_tilt_rad(self) -> float:
        ...
    @max_tilt_rad.setter
    def max_tilt_rad(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_pan_rad(self) -> float:
        ...
    @min_pan_rad.setter
    def min_pan_rad(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_tilt_rad(self) -> float:
        ...
    @min_tilt_rad.setter
    def min_tilt_rad(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def not_following_ms(self) -> float:
        ...
    @not_following_ms.setter
    def not_following_ms(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class HeadLink:
    """
    One camera's pan-tilt head: driver link + ok/unknown/reconnecting state
    """
    def __init__(self, camera_id: str, driver: DriverOptions, register_map: RegisterMap, options: HeadLinkOptions = ..., log: typing.Any = None) -> None:
        ...
    def angles_at(self, t_ns: typing.SupportsInt | typing.SupportsIndex, options: InterpolationOptions = ...) -> InterpolatedAngles:
        ...
    def command(self, pan_rad: typing.SupportsFloat | typing.SupportsIndex, tilt_rad: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    def history(self) -> list[HeadSample]:
        ...
    def latest_sample(self) -> HeadSample | None:
        ...
    def poll(self, now_ns: typing.SupportsInt | typing.SupportsIndex) -> HeadState:
        ...
    def request_enable(self) -> None:
        """
        An operator's re-enable: the next poll enables both axes
        """
    def shutdown(self) -> HwStatus:
        ...
    @property
    def camera_id(self) -> str:
        ...
    @property
    def drive(self) -> DriveState:
        """
        DriveState from the last successful poll
        """
    @property
    def drive_detail(self) -> str:
        """
        e.g. 'tilt alarm 0x0031', 'pan servo off'; '' when ok
        """
    @property
    def last_error(self) -> str:
        ...
    @property
    def num_drive_faults(self) -> int:
        ...
    @property
    def num_failed_attempts(self) -> int:
        ...
    @property
    def num_faults(self) -> int:
        ...
    @property
    def num_log_lines(self) -> int:
        ...
    @property
    def num_polls(self) -> int:
        ...
    @property
    def state(self) -> HeadState:
        ...
class HeadPoller:
    """
    Polls HeadLinks at a fixed rate, one C++ thread per link
    """
    def __init__(self, links: collections.abc.Sequence[HeadLink], rate_hz: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    def link_cycles(self, link: typing.SupportsInt | typing.SupportsIndex) -> int:
        ...
    def start(self) -> None:
        ...
    def stop(self) -> None:
        ...
    @property
    def max_cycle_ns(self) -> int:
        ...
    @property
    def num_cycles(self) -> int:
        """
        cycles of the least polled link
        """
    @property
    def num_links(self) -> int:
        ...
    @property
    def num_overruns(self) -> int:
        ...
    @property
    def running(self) -> bool:
        ...
class TrackingOptions:
    @typing.overload
    def __init__(self, data: dict[str, typing.Any]) -> None:
        ...
    @typing.overload
    def __init__(self, **fields: typing.Any) -> None:
        ...
    @staticmethod
    def from_dict(data: dict[str, typing.Any] | None, section: str = "", base: TrackingOptions | None = None) -> TrackingOptions:
        ...
    def todict(self) -> dict[str, typing.Any]:
        ...
    @staticmethod
    def fields() -> dict[str, str]:
        ...
    def check(self) -> None:
        ...
    @property
    def deadband_rad(self) -> float:
        ...
    @deadband_rad.setter
    def deadband_rad(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def latency_s(self) -> float:
        ...
    @latency_s.setter
    def latency_s(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def log_capacity(self) -> int:
        ...
    @log_capacity.setter
    def log_capacity(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def lost_hold_s(self) -> float:
        ...
    @lost_hold_s.setter
    def lost_hold_s(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_acceleration_rad_s2(self) -> float:
        ...
    @max_acceleration_rad_s2.setter
    def max_acceleration_rad_s2(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_speed_mm_s(self) -> float:
        ...
    @max_speed_mm_s.setter
    def max_speed_mm_s(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_velocity_rad_s(self) -> float:
        ...
    @max_velocity_rad_s.setter
    def max_velocity_rad_s(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_markers(self) -> int:
        ...
    @min_markers.setter
    def min_markers(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def search_height_mm(self) -> float:
        ...
    @search_height_mm.setter
    def search_height_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def search_max_mm(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[2, 1]"]:
        ...
    @search_max_mm.setter
    def search_max_mm(self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[2, 1]"]) -> None:
        ...
    @property
    def search_min_mm(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[2, 1]"]:
        ...
    @search_min_mm.setter
    def search_min_mm(self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[2, 1]"]) -> None:
        ...
    @property
    def search_period_s(self) -> float:
        ...
    @search_period_s.setter
    def search_period_s(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def velocity_smoothing(self) -> float:
        ...
    @velocity_smoothing.setter
    def velocity_smoothing(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class AimRegion:
    @typing.overload
    def __init__(self) -> None:
        ...
    @typing.overload
    def __init__(self, marker_indices: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex], offset_mm: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"] = ...) -> None:
        ...
    @property
    def marker_indices(self) -> list[int]:
        ...
    @marker_indices.setter
    def marker_indices(self, arg0: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex]) -> None:
        ...
    @property
    def offset_mm(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @offset_mm.setter
    def offset_mm(self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"]) -> None:
        ...
class HeadCommand:
    @property
    def available(self) -> bool:
        ...
    @property
    def goal_pan_rad(self) -> float:
        ...
    @property
    def goal_tilt_rad(self) -> float:
        ...
    @property
    def mode(self) -> TrackMode:
        ...
    @property
    def pan_rad(self) -> float:
        ...
    @property
    def reachable(self) -> bool:
        ...
    @property
    def target_in_world(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @property
    def tilt_rad(self) -> float:
        ...
class TrackingController:
    """
    Aims every pan-tilt camera at the predicted subject (tracking.h)
    """
    def __init__(self, heads: collections.abc.Sequence[PanTiltHead], start: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 2]", "flags.c_contiguous"], options: TrackingOptions = ...) -> None:
        """
        heads: list of PanTiltHead; start: (C, 2) pan, tilt rad
        """
    def available(self, camera: typing.SupportsInt | typing.SupportsIndex) -> bool:
        ...
    def clear_log(self) -> None:
        ...
    def log(self) -> dict:
        """
        The log as arrays: timestamp_ns (K,), camera (K,), mode (K,), available (K,), commanded_rad (K, 2), measured_rad (K, 2) (NaN where unknown)
        """
    def set_available(self, camera: typing.SupportsInt | typing.SupportsIndex, available: bool) -> None:
        """
        False: the head cannot follow (drive fault); it gets no command until True again
        """
    def set_latency(self, latency_s: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    def set_region(self, camera: typing.SupportsInt | typing.SupportsIndex, region: AimRegion) -> None:
        ...
    def update(self, markers: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 3]", "flags.c_contiguous"], timestamp_ns: typing.SupportsInt | typing.SupportsIndex, measured: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 2]"] | None = None) -> list[HeadCommand]:
        """
        markers (N, 3) mm (NaN rows missing), timestamp ns, measured (C, 2) rad (NaN unknown) -> list of HeadCommand
        """
    @property
    def commands(self) -> list[HeadCommand]:
        ...
    @property
    def mode(self) -> TrackMode:
        ...
    @property
    def num_cameras(self) -> int:
        ...
    @property
    def num_covering(self) -> int:
        ...
    @property
    def options(self) -> TrackingOptions:
        ...
    @property
    def predicted_target(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
class StreamEvent:
    """
    Members:

      CONNECTED

      CONNECTION_CLOSED

      CAPTURE_STARTED

      CAPTURE_STOPPED

      CALIBRATION_STARTED

      CALIBRATION_STOPPED

      RT_FROM_FILE_STARTED

      RT_FROM_FILE_STOPPED

      CAMERA_SETTINGS_CHANGED

      QTM_SHUTTING_DOWN
    """
    CALIBRATION_STARTED: typing.ClassVar[StreamEvent]
    CALIBRATION_STOPPED: typing.ClassVar[StreamEvent]
    CAMERA_SETTINGS_CHANGED: typing.ClassVar[StreamEvent]
    CAPTURE_STARTED: typing.ClassVar[StreamEvent]
    CAPTURE_STOPPED: typing.ClassVar[StreamEvent]
    CONNECTED: typing.ClassVar[StreamEvent]
    CONNECTION_CLOSED: typing.ClassVar[StreamEvent]
    QTM_SHUTTING_DOWN: typing.ClassVar[StreamEvent]
    RT_FROM_FILE_STARTED: typing.ClassVar[StreamEvent]
    RT_FROM_FILE_STOPPED: typing.ClassVar[StreamEvent]
    __members__: typing.ClassVar[dict[str, StreamEvent]]
    @typing.overload
    def __eq__(self, other: StreamEvent) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: StreamEvent) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class StreamServerOptions:
    allow_udp_redirect: bool
    bind_address: str
    server_name: str
    @typing.overload
    def __init__(self, data: dict[str, typing.Any]) -> None:
        ...
    @typing.overload
    def __init__(self, **fields: typing.Any) -> None:
        ...
    @staticmethod
    def from_dict(data: dict[str, typing.Any] | None, section: str = "", base: StreamServerOptions | None = None) -> StreamServerOptions:
        ...
    def todict(self) -> dict[str, typing.Any]:
        ...
    @staticmethod
    def fields() -> dict[str, str]:
        ...
    def check(self) -> None:
        ...
    @property
    def command_port(self) -> int:
        ...
    @command_port.setter
    def command_port(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def discovery_port(self) -> int:
        ...
    @discovery_port.setter
    def discovery_port(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def ingress_frames(self) -> int:
        ...
    @ingress_frames.setter
    def ingress_frames(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def legacy_port(self) -> int:
        ...
    @legacy_port.setter
    def legacy_port(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_backlog_bytes(self) -> int:
        ...
    @max_backlog_bytes.setter
    def max_backlog_bytes(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_clients(self) -> int:
        ...
    @max_clients.setter
    def max_clients(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_packet_bytes(self) -> int:
        ...
    @max_packet_bytes.setter
    def max_packet_bytes(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def partial_packet_timeout_ms(self) -> int:
        ...
    @partial_packet_timeout_ms.setter
    def partial_packet_timeout_ms(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def queue_frames(self) -> int:
        ...
    @queue_frames.setter
    def queue_frames(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def send_buffer_bytes(self) -> int:
        ...
    @send_buffer_bytes.setter
    def send_buffer_bytes(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
class StreamBody:
    def __init__(self, name: str, point_names: collections.abc.Sequence[str], points_mm: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], rgb_color: typing.SupportsInt | typing.SupportsIndex = 65280) -> None:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def point_names(self) -> list[str]:
        ...
class StreamCamera:
    def __init__(self, id: typing.SupportsInt | typing.SupportsIndex, position_mm: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(3)"], world_from_cam_rotation: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], pan_rad: typing.SupportsFloat | typing.SupportsIndex = 0.0, tilt_rad: typing.SupportsFloat | typing.SupportsIndex = 0.0, width: typing.SupportsInt | typing.SupportsIndex = 0, height: typing.SupportsInt | typing.SupportsIndex = 0, focal_px: typing.SupportsFloat | typing.SupportsIndex = 0.0, model: str = 'ptmocap pan-tilt') -> None:
        ...
    @property
    def id(self) -> int:
        ...
class StreamServer:
    """
    QTM real-time protocol server (qtm-rt, Qualisys SDK, motioncapture 'qualisys' clients)
    """
    def __init__(self, options: StreamServerOptions = ...) -> None:
        ...
    def clients(self) -> list:
        ...
    def publish(self, frame_number: typing.SupportsInt | typing.SupportsIndex, timestamp_us: typing.SupportsInt | typing.SupportsIndex, points_mm: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], residuals_mm: typing.Annotated[numpy.typing.ArrayLike, numpy.float64] | None = None, body_positions_mm: typing.Annotated[numpy.typing.ArrayLike, numpy.float64] | None = None, body_rotations: typing.Annotated[numpy.typing.ArrayLike, numpy.float64] | None = None, body_residuals_mm: typing.Annotated[numpy.typing.ArrayLike, numpy.float64] | None = None, unlabeled_mm: typing.Annotated[numpy.typing.ArrayLike, numpy.float64] | None = None, unlabeled_ids: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex] | None = None, skeletons: collections.abc.Sequence[tuple[numpy.typing.ArrayLike, numpy.typing.ArrayLike]] | None = None) -> None:
        """
        Queue one frame: (M, 3) labeled points (NaN missing), optional (M,) residuals, (B, 3) body positions (NaN untracked), (B, 3, 3) world_from_body rotations, (B,) residuals, (U, 3) unlabeled.
        """
    def send_event(self, event: StreamEvent) -> None:
        ...
    def set_cameras(self, cameras: collections.abc.Sequence[StreamCamera]) -> None:
        ...
    def set_parameters(self, frequency_hz: typing.SupportsFloat | typing.SupportsIndex, labels: collections.abc.Sequence[str], bones: collections.abc.Sequence[tuple[str, str]] = [], bodies: collections.abc.Sequence[StreamBody] = [], cameras: collections.abc.Sequence[StreamCamera] = [], calibration_time: str = '', skeletons: collections.abc.Sequence[StreamSkeleton] = []) -> None:
        ...
    def start(self) -> None:
        ...
    def stats(self) -> dict:
        ...
    def stop(self) -> None:
        ...
    @property
    def command_port(self) -> int:
        ...
    @property
    def discovery_port(self) -> int:
        ...
    @property
    def legacy_port(self) -> int:
        ...
    @property
    def running(self) -> bool:
        ...
def angle_status_name(arg0: AngleStatus) -> str:
    ...
def calibrate_joint(initial: collections.abc.Sequence[Camera], frame: CalibrationFrame, observations: collections.abc.Sequence[dict], options: JointCalibrationOptions = ...) -> JointCalibrationSummary:
    """
    Joint refinement of all cameras (+ marker positions); observations: one dict per camera with keys pan, tilt, marker_ids, pixels[, timestamps_ns].
    """
def calibrate_pan_tilt(initial: Camera, frame: CalibrationFrame, pan: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], tilt: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], marker_ids: typing.Annotated[numpy.typing.ArrayLike, numpy.int64, "[m, 1]"], pixels: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 2]"], timestamps_ns: typing.Annotated[numpy.typing.ArrayLike, numpy.int64, "[m, 1]"] | None = None, options: PanTiltCalibrationOptions = ...) -> PanTiltCalibrationSummary:
    """
    All-at-once calibration of one pan-tilt camera from observations of a calibration frame (angles rad, pixels (N, 2)); returns a PanTiltCalibrationSummary (check .status).
    """
def calibrate_pan_tilt_sequential(initial: Camera, frame: CalibrationFrame, pan: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], tilt: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], marker_ids: typing.Annotated[numpy.typing.ArrayLike, numpy.int64, "[m, 1]"], pixels: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 2]"], timestamps_ns: typing.Annotated[numpy.typing.ArrayLike, numpy.int64, "[m, 1]"] | None = None, options: PanTiltCalibrationOptions = ...) -> PanTiltCalibrationSummary:
    """
    The sequential baseline (pan axis, then tilt axis, then camera).
    """
def camera_param_names() -> list[str]:
    ...
def canonical_head(head: PanTiltHead) -> PanTiltHead:
    """
    The equivalent head in the calibration gauge (pan link identity, tilt theta_offset = d = 0).
    """
def centre_error_mm(estimate: Camera, truth: Camera, pan: typing.SupportsFloat | typing.SupportsIndex, tilt: typing.SupportsFloat | typing.SupportsIndex) -> float:
    """
    Distance between the optical centres at (pan, tilt) (mm).
    """
def circle_rect_area(r: typing.SupportsFloat | typing.SupportsIndex, x0: typing.SupportsFloat | typing.SupportsIndex, x1: typing.SupportsFloat | typing.SupportsIndex, y0: typing.SupportsFloat | typing.SupportsIndex, y1: typing.SupportsFloat | typing.SupportsIndex) -> float:
    ...
def drive_state_name(state: DriveState) -> str:
    """
    'ok', 'disabled', 'alarm' or 'not-following'
    """
def estimate_background(image: numpy.ndarray, row_step: typing.SupportsInt | typing.SupportsIndex = 16, col_step: typing.SupportsInt | typing.SupportsIndex = 8) -> tuple[float, float]:
    """
    Background level and noise sigma (DN) of an image from a sparse histogram.
    """
def head_gauge_fixed_indices() -> list[int]:
    ...
def interpolate_head_angles(samples: collections.abc.Sequence[HeadSample], t_ns: typing.SupportsInt | typing.SupportsIndex, options: InterpolationOptions = ...) -> InterpolatedAngles:
    """
    Head angles at t_ns from samples sorted by timestamp_ns (linear; flags extrapolation, gaps, out of range)
    """
def make_scene_model(names: collections.abc.Sequence[str], models: collections.abc.Sequence[BodyModelData]) -> tuple[BodyModelData, list[int], list[int], list[int], list[int]]:
    ...
def numbered_subject_names(base: str, count: typing.SupportsInt | typing.SupportsIndex) -> list[str]:
    ...
def make_table1_case(markers_per_part: typing.SupportsInt | typing.SupportsIndex, num_points: typing.SupportsInt | typing.SupportsIndex, seed: typing.SupportsInt | typing.SupportsIndex) -> tuple[BodyModelData, ..., ...]:
    ...
def optical_axis_error_mm(estimate: Camera, truth: Camera, pan: typing.SupportsFloat | typing.SupportsIndex, tilt: typing.SupportsFloat | typing.SupportsIndex, distance_mm: typing.SupportsFloat | typing.SupportsIndex = 4000.0) -> float:
    """
    Lateral miss (mm) at distance_mm between the two cameras' z axes.
    """
def pointing_error_mm(estimate: Camera, truth: Camera, pan: typing.SupportsFloat | typing.SupportsIndex, tilt: typing.SupportsFloat | typing.SupportsIndex, distance_mm: typing.SupportsFloat | typing.SupportsIndex = 4000.0) -> float:
    """
    Lateral miss (mm) at distance_mm of the model's optical axis (ray through its principal point) from the true ray through the same pixel, both at (pan, tilt).
    """
def pose_log_prior(part: PartModel, world_from_part_R: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 3]"], up: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"]) -> float:
    """
    Log prior (nats vs a uniform orientation) of a part's rotation from its vertical prior.
    """
def random_polyhedron(seed: typing.SupportsInt | typing.SupportsIndex, num_markers: typing.SupportsInt | typing.SupportsIndex, size_mm: typing.SupportsFloat | typing.SupportsIndex = 200.0, min_separation_mm: typing.SupportsFloat | typing.SupportsIndex = 40.0, min_distance_gap_mm: typing.SupportsFloat | typing.SupportsIndex = 6.0, max_tries: typing.SupportsInt | typing.SupportsIndex = 10000) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 3]"]:
    ...
def relative_rotation_log_prior(link: LinkModel, ra: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 3]"], rb: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 3]"]) -> float:
    """
    Log prior (nats vs the Haar measure) of two linked parts' rotations ra, rb (world_from_part).
    """
def render_disks(width: typing.SupportsInt | typing.SupportsIndex, height: typing.SupportsInt | typing.SupportsIndex, disks: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 7]", "flags.c_contiguous"], options: RenderOptions, noise_seed: typing.SupportsInt | typing.SupportsIndex = 1, camera_seed: typing.SupportsInt | typing.SupportsIndex = 1) -> numpy.typing.NDArray[numpy.uint8]:
    """
    Renders (N, 7) disks [u0 v0 u1 v1 radius_px peak_dn depth_mm] into an (H, W) uint8 image
    """
def simulate_pan_tilt_sweep(nominal: Camera, truth: Camera, frame: CalibrationFrame, num_orientations: typing.SupportsInt | typing.SupportsIndex = 50, offset_fraction_of_fov: typing.SupportsFloat | typing.SupportsIndex = 0.3, noise_px: typing.SupportsFloat | typing.SupportsIndex = 0.1, mis_association_fraction: typing.SupportsFloat | typing.SupportsIndex = 0.0, seed: typing.SupportsInt | typing.SupportsIndex = 1) -> dict:
    """
    Test helper: random sweep around the frame (the C++ tests' simulator).
    """
def steady_now_ns() -> int:
    """
    The steady clock HeadLink stamps samples with, ns
    """
BLOB_MERGED: int = 4
BLOB_SATURATED: int = 2
BLOB_SPLIT: int = 8
BLOB_TOUCHES_BORDER: int = 1
BLOB_TOUCHES_ROI: int = 16
FRAME_ANGLES_OUT_OF_RANGE: int = 8
FRAME_BAD_FLAGS_SIZE: int = 32
FRAME_FEWER_THAN_TWO_CAMERAS: int = 1
FRAME_INVALID_CENTROIDS: int = 16
FRAME_UNKNOWN_CAMERA: int = 2
FRAME_UNKNOWN_POSE: int = 4
POINT_FROM_MERGED: int = 2
POINT_TWO_VIEWS: int = 1
SIM_FLAG_DRAWN: int = 32
SIM_FLAG_IN_FRONT: int = 2
SIM_FLAG_IN_VIEW: int = 4
SIM_FLAG_MISSING: int = 1
SIM_FLAG_OCCLUDED_BY_BODY: int = 8
SIM_FLAG_OCCLUDED_BY_MARKER: int = 16
__version__: str = '0.1.0'

# ---- Wand calibration (cpp/ptm/calib/wand_calibration.h) -------------------------------------
class WandModel:
    def __init__(self, offsets_mm: collections.abc.Sequence[float]) -> None: ...
    @property
    def offsets_mm(self) -> list[float]: ...
    @property
    def num_markers(self) -> int: ...
    @property
    def length_mm(self) -> float: ...

class FixedCamera:
    def __init__(self, id: str, intrinsics: Intrinsics, rotation: numpy.typing.ArrayLike = ...,
                 translation: numpy.typing.ArrayLike = ...) -> None: ...
    @property
    def id(self) -> str: ...
    @property
    def intrinsics(self) -> Intrinsics: ...
    @property
    def rotation(self) -> numpy.typing.NDArray[numpy.float64]: ...
    @property
    def translation(self) -> numpy.typing.NDArray[numpy.float64]: ...
    @property
    def center(self) -> numpy.typing.NDArray[numpy.float64]: ...
    def to_camera(self) -> Camera: ...

class WandCalibrationOptions:
    min_sightings: int
    min_shared_frames: int
    coarse_loss_scale_px: float
    loss_scale_px: float
    outlier_threshold_px: float
    max_outlier_fraction: float
    estimate_focal_and_center: bool
    estimate_radial_distortion: bool
    estimate_tangential_distortion: bool
    max_num_iterations: int
    function_tolerance: float
    num_threads: int
    suspect_rms_factor: float
    def __init__(self) -> None: ...
    def check(self) -> tuple[bool, str]: ...

class WandCameraQuality:
    id: str
    num_sightings: int
    num_outliers: int
    rms_px: float
    p95_px: float
    initial_rms_px: float
    suspect: bool
    why_suspect: str

class WandCalibrationSummary:
    status: CalibStatus
    message: str
    cameras: list[FixedCamera]
    quality: list[WandCameraQuality]
    reference_camera: int
    num_frames: int
    iterations: int
    init_time_s: float
    solve_time_s: float
    rms_px: float
    cost_per_iteration: list[float]
    first_fine_iteration: int
    length_frames: list[int]
    length_error_mm: numpy.typing.NDArray[numpy.float64]
    length_error_mean_mm: float
    length_error_p95_mm: float
    wand_points: numpy.typing.NDArray[numpy.float64]
    wand_directions: numpy.typing.NDArray[numpy.float64]
    def is_valid(self) -> tuple[bool, str]: ...

class FloorAlignment:
    ok: bool
    message: str
    rotation: numpy.typing.NDArray[numpy.float64]
    translation: numpy.typing.NDArray[numpy.float64]
    assignment: list[int]
    rms_mm: float

class BumpCamera:
    id: str
    num_sightings: int
    rms_saved_px: float
    rms_refit_px: float
    displacement_px: float
    rotation_deg: float
    translation_mm: float
    judged: bool
    moved: bool

class BumpSummary:
    status: CalibStatus
    message: str
    cameras: list[BumpCamera]
    moved: list[str]

def detect_wand(centroids: numpy.typing.ArrayLike, wand: WandModel,
                max_line_distance_px: float = 1.5, max_ratio_error: float = 0.04,
                max_centroids: int = 16) -> numpy.typing.NDArray[numpy.float64] | None: ...
def calibrate_wand(initial: collections.abc.Sequence[FixedCamera], wand: WandModel,
                   frames: numpy.typing.ArrayLike, cameras: numpy.typing.ArrayLike,
                   pixels: numpy.typing.ArrayLike, options: WandCalibrationOptions = ...,
                   progress: collections.abc.Callable[[int, int, float], None] | None = None
                   ) -> WandCalibrationSummary: ...
def triangulate_static_markers(cameras: collections.abc.Sequence[FixedCamera],
                               centroids: collections.abc.Sequence[numpy.typing.ArrayLike],
                               max_px: float = 2.0, min_views: int = 3, merge_mm: float = 5.0
                               ) -> numpy.typing.NDArray[numpy.float64]: ...
def align_floor_frame(model_in_world: numpy.typing.ArrayLike, measured: numpy.typing.ArrayLike,
                      max_rms_mm: float = 5.0) -> FloorAlignment: ...
def apply_world_frame(rotation: numpy.typing.ArrayLike, translation: numpy.typing.ArrayLike,
                      cameras: collections.abc.Sequence[FixedCamera]) -> list[FixedCamera]: ...
def check_bump(saved: collections.abc.Sequence[FixedCamera], wand: WandModel,
               frames: numpy.typing.ArrayLike, cameras: numpy.typing.ArrayLike,
               pixels: numpy.typing.ArrayLike, max_displacement_px: float = 0.2,
               min_sightings: int = 10) -> BumpSummary: ...
def simulate_wand_scene(num_cameras: int = 4, num_frames: int = 300, noise_px: float = 0.1,
                        seed: int = 1) -> dict[str, typing.Any]: ...

# ---- skeleton (cpp/bindings/skeleton.cc; ptmocap.skeleton)
class HingeAxis:
    axis_a: numpy.typing.NDArray[numpy.float64]
    axis_b: numpy.typing.NDArray[numpy.float64]
    ratio: float
    frames: int
    def __init__(self) -> None: ...

class Bone:
    name: str
    part: int
    parent: int
    kind: str
    joint_in_parent_part: numpy.typing.NDArray[numpy.float64]
    joint_in_part: numpy.typing.NDArray[numpy.float64]
    part_from_segment: numpy.typing.NDArray[numpy.float64]
    hinge_axis_in_part: numpy.typing.NDArray[numpy.float64]
    sequence: str
    offset_in_parent_segment: numpy.typing.NDArray[numpy.float64]
    length_mm: float

class SkeletonData:
    bones: list[Bone]
    world_from_lab: numpy.typing.NDArray[numpy.float64]
    num_parts: int

class SkeletonSolver:
    def __init__(self, skeleton: SkeletonData, continuity_sigma_rad: float = 0.1,
                 prior_sigma_rad: float = 0.5, max_iterations: int = 10) -> None: ...
    def reset(self) -> None: ...
    def solve_batch(self, rotations: numpy.typing.ArrayLike, translations: numpy.typing.ArrayLike,
                    found: numpy.typing.ArrayLike) -> dict[str, numpy.typing.NDArray[typing.Any]]: ...

def fit_hinge_axis(rot_a: numpy.typing.ArrayLike, rot_b: numpy.typing.ArrayLike,
                   min_frames: int = 20) -> HingeAxis | None: ...
def compose_angles(angles_rad: numpy.typing.ArrayLike, sequence: str
                   ) -> numpy.typing.NDArray[numpy.float64]: ...
def decompose_angles(rotation: numpy.typing.ArrayLike, sequence: str,
                     previous: numpy.typing.ArrayLike | None = None,
                     gimbal_tolerance_rad: float = 1e-6
                     ) -> tuple[numpy.typing.NDArray[numpy.float64], bool]: ...
def build_skeleton(model: BodyModelData, root: str = "",
                   hinges: collections.abc.Sequence[tuple[str, HingeAxis]] = ...,
                   hinge_max_ratio: float = 1.0, default_sequence: str = "ZXY",
                   sequences: collections.abc.Sequence[tuple[str, str]] = ...) -> SkeletonData: ...

class PanTiltWandSummary:
    status: CalibStatus
    message: str
    cameras: list[Camera]
    quality: list[WandCameraQuality]
    reference_camera: int
    num_frames: int
    iterations: int
    solve_time_s: float
    rms_px: float
    cost_per_iteration: list[float]
    first_fine_iteration: int
    length_frames: list[int]
    length_error_mm: numpy.typing.NDArray[numpy.float64]
    length_error_mean_mm: float
    length_error_p95_mm: float

def calibrate_wand_pan_tilt(initial: collections.abc.Sequence[Camera], wand: WandModel,
                            frames: numpy.typing.ArrayLike, cameras: numpy.typing.ArrayLike,
                            pixels: numpy.typing.ArrayLike, pan: numpy.typing.ArrayLike,
                            tilt: numpy.typing.ArrayLike, options: WandCalibrationOptions = ...,
                            progress: collections.abc.Callable[[int, int, float], None] | None = None
                            ) -> PanTiltWandSummary: ...
def apply_world_frame_heads(rotation: numpy.typing.ArrayLike, translation: numpy.typing.ArrayLike,
                            cameras: collections.abc.Sequence[Camera]) -> list[Camera]: ...

class StreamSkeleton:
    name: str
    def __init__(self, name: str, segment_names: collections.abc.Sequence[str],
                 parents: collections.abc.Sequence[int], offsets_mm: numpy.typing.ArrayLike) -> None: ...
