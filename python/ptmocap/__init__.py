"""ptmocap: realtime optical motion capture with pan-tilt camera tracking.

The C++ engine lives in :mod:`ptmocap._core`; this package adds configuration, file I/O, the
command line and test harnesses.
"""

from __future__ import annotations

# Developer builds keep the extension in <build>/python/ptmocap/; with <build>/python on sys.path
# this finds it beside the sources.
__path__ = __import__("pkgutil").extend_path(__path__, __name__)

from . import _core  # noqa: E402
from ._core import Camera, DhLink, Intrinsics, JointLimits, PanTiltHead  # noqa: E402
from .config import CameraConfig, StudioConfig, load_studio_config, save_studio_config  # noqa: E402
from .errors import ConfigError, FileFormatError, PtmocapError  # noqa: E402
from .io import Take, read_take, write_take  # noqa: E402

__version__ = _core.__version__

__all__ = [
    "Camera",
    "CameraConfig",
    "ConfigError",
    "DhLink",
    "FileFormatError",
    "Intrinsics",
    "JointLimits",
    "PanTiltHead",
    "PtmocapError",
    "StudioConfig",
    "Take",
    "load_studio_config",
    "read_take",
    "save_studio_config",
    "write_take",
]

from .label import BodyModel, Labeler  # noqa: E402

__all__ += ["BodyModel", "Labeler"]
