"""Exceptions raised by ptmocap. Every message names the thing and the place."""

from __future__ import annotations

__all__ = ["PtmocapError", "FileFormatError", "ConfigError"]


class PtmocapError(Exception):
    """Base class of ptmocap's own errors."""


class FileFormatError(PtmocapError, ValueError):
    """A marker, centroid or take file is missing, truncated or malformed.

    The message starts with the file's path and says what is wrong (and where: line, frame).
    """

    def __init__(self, path: object, message: str) -> None:
        self.path = str(path)
        self.reason = message
        super().__init__(f"{self.path}: {message}")


class ConfigError(PtmocapError, ValueError):
    """A studio configuration (YAML) is invalid; the message names the key path, e.g.
    ``cameras[2].head.pan.a: expected a number``."""

    def __init__(self, key_path: str, message: str, source: object | None = None) -> None:
        self.key_path = key_path
        self.reason = message
        self.source = None if source is None else str(source)
        where = f"{self.source}: " if self.source else ""
        super().__init__(f"{where}{key_path}: {message}")
