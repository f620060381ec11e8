"""C3D files through ezc3d, to and from :class:`~ptmocap.io.take.Take`.

* Positions are converted to millimetres from ``POINT:UNITS`` (m, cm, mm; empty = mm, as some
  writers leave it empty although the values are mm).
* The fourth word of each point is decoded as the C3D specification has it (c3d.org, "Notes for
  programmers - Integer / Floating point 3D data"): read as a signed integer, negative = missing;
  the high byte's bits 0-6 are the cameras that saw the point, the low byte the residual in units
  of ``|POINT:SCALE|``, 0 = estimated (filled/interpolated). ezc3d 1.7.2 swaps the two bytes on
  read and on write (and keeps a header scale of -1 whatever POINT:SCALE says), so this module
  reads and writes that word and the header scale itself (``_point_words``, ``_patch``).
* Missing points (word < 0, NaN, or all three coordinates exactly 0) become NaN; estimated ones
  get :data:`~ptmocap.io.take.FLAG_ESTIMATED`.
* ``first_frame`` is the C3D header's 1-based first frame.
* ``metadata["virtual"]``: the labels that are computed, not seen by cameras (see
  :mod:`ptmocap.io.virtual`); ``metadata["subjects"]``: SUBJECTS:NAMES, when present.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import FileFormatError
from .atomic import atomic_path
from .take import FLAG_ESTIMATED, Take
from .virtual import virtual_labels

__all__ = ["read_c3d", "write_c3d"]

_UNIT_SCALE = {"mm": 1.0, "": 1.0, "m": 1000.0, "cm": 10.0}


def read_c3d(path: str | os.PathLike) -> Take:
    import ezc3d

    p = Path(path)
    if not p.is_file():
        raise FileFormatError(p, "no such file")
    if p.stat().st_size < 512:
        raise FileFormatError(p, f"truncated: {p.stat().st_size} bytes is less than a C3D header")
    _check_structure(p)
    try:
        c = ezc3d.c3d(str(p))
    except Exception as e:  # ezc3d raises RuntimeError/IndexError on garbage
        raise FileFormatError(p, f"not a readable C3D file ({type(e).__name__}: {e})") from None
    try:
        params = c["parameters"]["POINT"]
        labels = [str(s).strip() for s in params["LABELS"]["value"]]
        # More than 255 points spill into LABELS2, LABELS3, ...
        k = 2
        while f"LABELS{k}" in params:
            labels += [str(s).strip() for s in params[f"LABELS{k}"]["value"]]
            k += 1
        rate = float(c["header"]["points"]["frame_rate"])
        units_val = params["UNITS"]["value"] if "UNITS" in params else []
        units = str(units_val[0]).strip().lower() if len(units_val) else ""
        data = np.asarray(c["data"]["points"], dtype=np.float64)
        first = int(c["header"]["points"]["first_frame"]) + 1
        resid = c["data"]["meta_points"]["residuals"]
    except (KeyError, IndexError, TypeError) as e:
        raise FileFormatError(p, f"C3D is missing POINT data ({e})") from None
    _check_size(p, c)
    n_points = data.shape[1]
    words = _point_words(p, c, data.shape[2], n_points)
    labels = labels[:n_points]
    if len(labels) < n_points:
        labels += [f"*{i}" for i in range(len(labels), n_points)]
    labels = _unique(labels)
    if units not in _UNIT_SCALE:
        raise FileFormatError(p, f"POINT:UNITS '{units}' is not one of m, cm, mm")
    pts = np.transpose(data[:3], (2, 1, 0)) * _UNIT_SCALE[units]
    if words is None:  # a layout we do not decode ourselves: ezc3d's values, bytes swapped back
        words = _words_from_ezc3d(c, resid)
    scale = abs(float(params["SCALE"]["value"][0])) if "SCALE" in params else 1.0
    residuals = (words & 0xFF).astype(np.float64) * scale * _UNIT_SCALE[units]
    masks = ((words >> 8) & 0x7F).astype(np.uint8)
    missing = (words < 0) | ~np.isfinite(pts).all(axis=2) | (pts == 0).all(axis=2)
    pts[missing] = np.nan
    residuals[missing] = np.nan
    masks[missing] = 0
    flags = np.where(~missing & ((words & 0xFF) == 0), FLAG_ESTIMATED, 0).astype(np.uint8)
    if not np.isfinite(rate) or rate <= 0:
        raise FileFormatError(p, f"point rate {rate} is not a positive number")
    meta = {"source": str(p), "virtual": virtual_labels(labels, c["parameters"])}
    subjects = c["parameters"].get("SUBJECTS", {}).get("NAMES", {}).get("value", [])
    if len(subjects):
        meta["subjects"] = [str(n).strip() for n in subjects]
    return Take(points=pts, labels=labels, rate=rate, first_frame=first, residuals=residuals,
                flags=flags, metadata=meta, camera_masks=masks)


def _point_words(p: Path, c, n_frames: int, n_points: int) -> np.ndarray | None:
    """(F, M) int32: the fourth word of every point, read from the file's bytes. None for a
    layout not handled here (DEC floats, a data section shorter than the frames)."""
    import struct

    raw = p.read_bytes()
    start_block = struct.unpack_from("<H", raw, 16)[0]
    try:
        start_block = int(c["parameters"]["POINT"]["DATA_START"]["value"][0]) or start_block
        scale = float(c["parameters"]["POINT"]["SCALE"]["value"][0])
    except (KeyError, IndexError, TypeError, ValueError):
        return None
    processor = raw[(raw[0] - 1) * 512 + 3]
    if processor == 85 and scale < 0:
        return None
    big = processor == 86
    analog = struct.unpack_from(">H" if big else "<H", raw, 4)[0]
    word = 4 if scale < 0 else 2
    stride = 4 * n_points + analog
    start = (start_block - 1) * 512
    count = n_frames * stride
    if n_points == 0 or start < 0 or start + word * count > len(raw):
        return None
    dtype = (">" if big else "<") + ("f4" if scale < 0 else "i2")
    block = np.frombuffer(raw, dtype, count, start).reshape(n_frames, stride)
    w4 = block[:, 3:4 * n_points:4]
    if scale < 0:
        w4 = np.where(np.isfinite(w4), w4, -1.0)
        w4 = np.clip(np.trunc(w4), -32768, 32767)
    return w4.astype(np.int32)


def _words_from_ezc3d(c, resid) -> np.ndarray:
    """The fourth word rebuilt from ezc3d's reading of it, which takes the high byte for the
    residual and the low byte's bits 0-6 for the cameras (the low byte's bit 7 is lost)."""
    scale = abs(float(c["parameters"]["POINT"]["SCALE"]["value"][0])) or 1.0
    r = np.transpose(np.asarray(resid, dtype=np.float64)[0], (1, 0))
    m = np.asarray(c["data"]["meta_points"]["camera_masks"], dtype=bool)
    low = np.zeros(r.shape, np.int32)
    for k in range(min(7, m.shape[0])):
        low |= np.transpose(m[k], (1, 0)).astype(np.int32) << k
    high = np.clip(np.round(np.where(r > 0, r, 0) / scale), 0, 127).astype(np.int32)
    return np.where(r < 0, -1, (high << 8) | low)


def _check_structure(p: Path) -> None:
    """Checks the header and walks the parameter section before ezc3d reads the file: ezc3d
    trusts both, and on a damaged file reads for tens of seconds (a parameter section or data
    block past the end of the file) or raises only after that. Layout: C3D.org, "The C3D File
    Format User Guide", ch. 3 (header) and 4 (parameter records)."""
    import struct

    size = p.stat().st_size
    with open(p, "rb") as f:
        raw = f.read()
    param_block, magic = raw[0], raw[1]
    if magic != 0x50:
        raise FileFormatError(p, f"not a C3D file (header byte 2 is {magic}, C3D has 80)")
    start = (param_block - 1) * 512
    if param_block < 2 or start + 4 > size:
        raise FileFormatError(p, f"header: the parameter section at block {param_block} is "
                              f"{'inside the header' if param_block < 2 else 'past the end'} "
                              f"(the file has {size} bytes)")
    processor = raw[start + 3]
    if processor not in (84, 85, 86):
        raise FileFormatError(p, f"parameter section (byte {start}): processor type {processor} "
                              "is not 84, 85 or 86 (Intel, DEC, MIPS)")
    i16 = struct.Struct(">h" if processor == 86 else "<h")
    off = start + 4

    def past_end(what: str, at: int) -> FileFormatError:
        return FileFormatError(p, f"parameter section: the {what} of the record at byte {off} "
                               f"ends at byte {at}, past the end of the file ({size} bytes)")

    while off + 2 <= size:
        n_chars, group = struct.unpack_from("<bb", raw, off)
        if n_chars == 0:
            break
        name_end = off + 2 + abs(n_chars)
        if name_end + 2 > size:
            raise past_end("name", name_end + 2)
        (step,) = i16.unpack_from(raw, name_end)
        body = name_end + 2
        if group >= 0:  # a parameter: type, dimensions, data
            if body + 2 > size:
                raise past_end("type", body + 2)
            dtype, ndims = struct.unpack_from("<bB", raw, body)
            if dtype not in (-1, 1, 2, 4) or ndims > 7:
                raise FileFormatError(p, f"parameter section: the record at byte {off} has data "
                                      f"type {dtype} and {ndims} dimensions (C3D: type -1, 1, 2 or"
                                      " 4, at most 7 dimensions)")
            if body + 2 + ndims > size:
                raise past_end("dimensions", body + 2 + ndims)
            count = int(np.prod(np.frombuffer(raw, np.uint8, ndims, body + 2), dtype=np.int64))
            body += 2 + ndims + abs(dtype) * count
        if body + 1 > size or body + 1 + raw[body] > size:
            raise past_end("data and description", body + 1 + (raw[body] if body < size else 0))
        if step == 0:  # the last record
            break
        if step < 0 or name_end + step <= off:
            raise FileFormatError(p, f"parameter section: the record at byte {off} points "
                                  f"backwards (offset {step})")
        off = name_end + step
    n_points, analog, first, last = struct.unpack_from("<HHHH", raw, 2)
    data_block = struct.unpack_from("<H", raw, 16)[0]
    if last >= first and (n_points or analog) and (data_block - 1) * 512 > size:
        raise FileFormatError(p, f"truncated: the header puts the data at block {data_block} "
                              f"(byte {(data_block - 1) * 512}) but the file has {size} bytes")


def _check_size(p: Path, c) -> None:
    """ezc3d reads a truncated file without complaint (it shortens the frame range): compare the
    size that the file's own header and parameters promise with the size on disk."""
    import struct

    try:
        with open(p, "rb") as f:
            head = f.read(512)
        n_pts, analog_per_frame, first, last = struct.unpack_from("<HHHH", head, 2)
        start = int(c["parameters"]["POINT"]["DATA_START"]["value"][0])
        scale = float(c["parameters"]["POINT"]["SCALE"]["value"][0])
    except (KeyError, IndexError, TypeError, ValueError, OverflowError, struct.error):
        return
    n_frames = last - first + 1  # the raw header's range (ezc3d rewrites its copy to what it read)
    if last == 65535 or n_frames <= 0:  # capped 16-bit header: nothing reliable to compare
        return
    word = 4 if scale < 0 else 2
    expected = (start - 1) * 512 + word * n_frames * (4 * n_pts + analog_per_frame)
    actual = p.stat().st_size
    if actual < expected:
        raise FileFormatError(p, f"truncated: the header promises {n_frames} frames of "
                              f"{n_pts} points ({expected} bytes) but the file has {actual} bytes")


def _unique(labels: list[str]) -> list[str]:
    out, seen = [], {}
    for name in labels:
        name = name or "unnamed"
        if name in seen:
            seen[name] += 1
            name = f"{name}_{seen[name]}"
        else:
            seen[name] = 0
        out.append(name)
    return out


#: Residual units per point word: 127, not 255, so that ezc3d (which reads the residual byte's
#: bits 0-6 as its camera mask) keeps every bit.
_MAX_RESIDUAL_UNITS = 127


def c3d_point_scale(take: Take) -> float:
    """The POINT:SCALE magnitude written for ``take``: the largest coordinate / 32000 (the
    spec's rule, so the file converts to integer format), raised when needed so that the largest
    residual fits the residual byte; its resolution is this many mm."""
    pts = take.points[np.isfinite(take.points)]
    scale = float(np.max(np.abs(pts))) / 32000.0 if pts.size else 1.0
    if take.residuals is not None:
        r = take.residuals[np.isfinite(take.residuals) & (take.residuals > 0)]
        if r.size:
            scale = max(scale, float(r.max()) / _MAX_RESIDUAL_UNITS)
    return max(scale, 1e-4)


def c3d_point_words(take: Take, scale: float) -> np.ndarray:
    """(F, M) int32 fourth words: -1 missing; 0 estimated; for a measured point the camera mask
    (bits 0-6 = cameras 1-7) in the high byte and the residual / ``scale`` in the low byte, at
    least 1 (a measured point whose residual is not known gets 1 unit)."""
    present = take.visible()
    est = take.estimated() & present
    res = take.residuals if take.residuals is not None else np.full(present.shape, np.nan)
    units = np.where(np.isfinite(res) & (res > 0), np.round(np.nan_to_num(res) / scale), 1.0)
    units = np.clip(units, 1, _MAX_RESIDUAL_UNITS).astype(np.int32)
    masks = (np.zeros(present.shape, np.int32) if take.camera_masks is None
             else take.camera_masks.astype(np.int32) & 0x7F)
    words = (masks << 8) | units
    words = np.where(est, 0, words)
    return np.where(present, words, -1).astype(np.int32)


def write_c3d(path: str | os.PathLike, take: Take) -> None:
    """Writes ``take`` as a float C3D (Intel): POINT:SCALE from :func:`c3d_point_scale`, each
    point's fourth word from :func:`c3d_point_words`, POINT:UNITS mm, RATE, LABELS (with the
    subject prefix ``metadata["subject"] + ":"`` when set, and SUBJECTS group; or the SUBJECTS
    group of ``metadata["subjects"]`` when every marker carries one of their prefixes), DESCRIPTIONS
    (``metadata["descriptions"]`` or marker/unlabeled), the ANALOG group with the channels of
    ``metadata["analog"]`` (:func:`_analog`; none, the studio records none, is an ANALOG group
    with USED 0), TRIAL:ACTUAL_START_FIELD/END_FIELD, MANUFACTURER; and for each entry of
    ``metadata["point_groups"]`` (group -> labels of the take, e.g. ``ANGLES``), the POINT
    parameter of that name listing them, as Vicon writes its computed channels (ANGLES with
    POINT:ANGLE_UNITS deg)."""
    import ezc3d

    F, M = take.points.shape[:2]
    scale = c3d_point_scale(take)
    subject = str(take.metadata.get("subject") or "").strip()
    prefix = f"{subject}:" if subject else ""
    labels = [n if not prefix or n.startswith(prefix) or n.startswith("*") else prefix + n
              for n in take.labels]
    # Several subjects (a scene, ptmocap.scene): SUBJECTS lists them when every marker carries
    # one of their prefixes.
    subjects = [] if subject else [str(n).strip() for n in take.metadata.get("subjects") or []]
    if subjects and not all(n.startswith("*") or n.split(":", 1)[0] in subjects and ":" in n for n in labels):
        subjects = []
    descriptions = take.metadata.get("descriptions")
    if not descriptions or len(descriptions) != M:
        descriptions = ["unlabeled trajectory" if n.startswith("*") else "marker"
                        for n in take.labels]
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [take.rate]
    c["parameters"]["POINT"]["LABELS"]["value"] = labels
    c["parameters"]["POINT"]["DESCRIPTIONS"]["value"] = [str(d) for d in descriptions]
    c["parameters"]["POINT"]["SCALE"]["value"] = [-scale]
    c["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    analog = _analog(take)
    c["parameters"]["ANALOG"]["RATE"]["value"] = [analog["rate_hz"]]
    c["parameters"]["ANALOG"]["FORMAT"]["value"] = ["SIGNED"]
    c["parameters"]["ANALOG"]["BITS"]["value"] = np.array([16])
    n_ch = len(analog["labels"])
    if n_ch:
        c["parameters"]["ANALOG"]["LABELS"]["value"] = analog["labels"]
        c["parameters"]["ANALOG"]["DESCRIPTIONS"]["value"] = analog["descriptions"]
        c["parameters"]["ANALOG"]["UNITS"]["value"] = analog["units"]
        c["parameters"]["ANALOG"]["SCALE"]["value"] = [1.0] * n_ch
        c["parameters"]["ANALOG"]["OFFSET"]["value"] = np.zeros(n_ch, dtype=np.int64)
    last = take.first_frame + F - 1
    _add_int(c, "TRIAL", "ACTUAL_START_FIELD", [take.first_frame & 0xFFFF, take.first_frame >> 16])
    _add_int(c, "TRIAL", "ACTUAL_END_FIELD", [last & 0xFFFF, last >> 16])
    c.add_parameter("TRIAL", "CAMERA_RATE", [take.rate])
    c.add_parameter("MANUFACTURER", "COMPANY", ["ptmocap"])
    c.add_parameter("MANUFACTURER", "SOFTWARE", ["ptmocap (ezc3d writer)"])
    if subject:
        _add_int(c, "SUBJECTS", "USED", [1])
        c.add_parameter("SUBJECTS", "NAMES", [subject])
        c.add_parameter("SUBJECTS", "LABEL_PREFIXES", [prefix])
        _add_int(c, "SUBJECTS", "USES_PREFIXES", [1])
    elif subjects:
        _add_int(c, "SUBJECTS", "USED", [len(subjects)])
        c.add_parameter("SUBJECTS", "NAMES", subjects)
        c.add_parameter("SUBJECTS", "LABEL_PREFIXES", [f"{n}:" for n in subjects])
        _add_int(c, "SUBJECTS", "USES_PREFIXES", [1])
    written = dict(zip(take.labels, labels))
    for group, names in (take.metadata.get("point_groups") or {}).items():
        unknown = [n for n in names if n not in written]
        if unknown:
            raise ValueError(f"metadata point_groups {group}: {unknown[:3]} not among the take's labels")
        c.add_parameter("POINT", str(group), [written[n] for n in names])
        if group == "ANGLES":
            c.add_parameter("POINT", "ANGLE_UNITS", ["deg"])
    data = np.ones((4, M, F))
    data[:3] = np.transpose(take.points, (2, 1, 0))
    c["data"]["points"] = data
    c["data"]["analogs"] = analog["samples"].T[np.newaxis].astype(np.float64)
    # The fourth words are written by _patch; ezc3d's own encoding of them is not the spec's.
    c["data"]["meta_points"] = {
        "residuals": np.where(take.visible(), 1.0, -1.0).T[np.newaxis].astype(np.float64),
        "camera_masks": np.zeros((7, M, F), dtype=bool),
    }
    words = c3d_point_words(take, scale)
    with atomic_path(path) as tmp:
        c.write(str(tmp))
        _patch(tmp, take.first_frame, last, -scale, words)


def _analog(take: Take) -> dict:
    """The take's analog channels, ``metadata["analog"]``: ``labels``, ``units``,
    ``descriptions`` (optional), ``rate_hz`` (a whole multiple of the frame rate) and
    ``samples`` (frames x rate_hz / rate, channels); none (one empty sample a frame) without it."""
    a = take.metadata.get("analog") or {}
    labels = [str(n) for n in a.get("labels", [])]
    if not labels:
        return {"labels": [], "rate_hz": take.rate, "samples": np.zeros((take.num_frames, 0))}
    rate = float(a.get("rate_hz", take.rate))
    per_frame = rate / take.rate
    samples = np.asarray(a.get("samples"), dtype=np.float64)
    if abs(per_frame - round(per_frame)) > 1e-9 or per_frame < 1:
        raise ValueError(f"analog rate {rate:g} Hz is not a whole multiple of the frame rate "
                         f"{take.rate:g} Hz")
    want = (take.num_frames * int(round(per_frame)), len(labels))
    if samples.shape != want:
        raise ValueError(f"analog samples are {samples.shape}, expected {want} (samples x channels)")
    units = [str(u) for u in a.get("units", ["V"] * len(labels))]
    desc = [str(d) for d in a.get("descriptions", labels)]
    return {"labels": labels, "units": units, "descriptions": desc, "rate_hz": rate,
            "samples": samples}


def _add_int(c, group: str, name: str, values: list[int]) -> None:
    """An integer (C3D type 2) parameter: ezc3d's add_parameter stores a list of ints as floats
    (type 4), which readers that expect integers (the c3d package's first frame) reject."""
    c.add_parameter(group, name, int(values[0]))
    c["parameters"][group][name]["value"] = np.array(values, dtype=np.int64)


def _patch(path: Path, first: int, last: int, scale: float, words: np.ndarray) -> None:
    """Sets what ezc3d writes otherwise: the header's first and last frame (words 4-5, ezc3d
    always writes 1), its scale (words 7-8, ezc3d keeps -1) and the fourth word of every point
    in the float data section (Intel, POINT:DATA_START = header word 9)."""
    import struct

    raw = bytearray(path.read_bytes())
    struct.pack_into("<H", raw, 6, min(first, 65535))
    struct.pack_into("<H", raw, 8, min(last, 65535))
    struct.pack_into("<f", raw, 12, scale)
    n_points, analog = struct.unpack_from("<HH", raw, 2)
    F, M = words.shape
    if M:
        start = (struct.unpack_from("<H", raw, 16)[0] - 1) * 512
        stride = 4 * n_points + analog
        block = np.frombuffer(raw, "<f4", F * stride, start).reshape(F, stride).copy()
        block[:, 3:4 * M:4] = words.astype(np.float32)
        raw[start:start + block.nbytes] = block.tobytes()
    path.write_bytes(bytes(raw))
