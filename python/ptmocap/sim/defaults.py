"""Defaults of the simulated studio for the shipped take (OpenSim ``walking2.c3d``).

The take's 30 physical markers (head, trunk, pelvis, 3-marker thigh and shank clusters, feet)
are rendered; its 14 virtual points (femoral condyles, malleoli and joint centres rebuilt by the
capture software) are not, since no camera could see them.

Body occlusion uses capsules whose ends are means of markers (see ``ptm/sim/occlusion.h`` for
the rules: a marker that defines a capsule, or lies inside it, is never hidden by it). The
marker set has no arm markers, so the arms are not modelled; the capsules are

==========  =================================================  ==================  =========
capsule     end A (mean of)                                    end B (mean of)     radius mm
==========  =================================================  ==================  =========
head        RFHD LFHD RBHD LBHD                                (same: a sphere)    100
trunk       C7 CLAV                                            ASIS + PSIS (4)     130
pelvis      LASI LPSI                                          RASI RPSI           100
L/R thigh   xASI xPSI                                          knee: xTH1-3 xTB1-3  75
L/R shank   knee: xTH1-3 xTB1-3                                xCAL xMT1 xMT2       55
L/R foot    xCAL                                               xMT1 xMT2            40
==========  =================================================  ==================  =========

The knee is approximated by the mean of the thigh and shank clusters (within ~3 cm of the
capture software's knee joint centre in this take).
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["DEFAULT_TAKE", "WALKING2_PHYSICAL", "WALKING2_CAPSULES", "default_take_path"]

#: File name of the shipped take (packaged in ``ptmocap/sim/data``).
DEFAULT_TAKE = "opensim-core_walking2.c3d"

#: The 30 physical markers of walking2 (tests/data/SOURCES.md).
WALKING2_PHYSICAL = [
    "RTH1", "RFHD", "RTH3", "LTH2", "LTH3", "LTB1", "LTB2", "LPSI", "LTH1", "RBHD", "LFHD",
    "RPSI", "T10", "LMT2", "LBHD", "C7", "RTB1", "RTB2", "RMT2", "RTB3", "LTB3", "RMT1", "RASI",
    "RTH2", "LASI", "LMT1", "RCAL", "STRN", "CLAV", "LCAL",
]


def _side(s: str) -> list[tuple[list[str], list[str], float]]:
    knee = [f"{s}TH1", f"{s}TH2", f"{s}TH3", f"{s}TB1", f"{s}TB2", f"{s}TB3"]
    return [
        ([f"{s}ASI", f"{s}PSI"], knee, 75.0),
        (knee, [f"{s}CAL", f"{s}MT1", f"{s}MT2"], 55.0),
        ([f"{s}CAL"], [f"{s}MT1", f"{s}MT2"], 40.0),
    ]


#: (end A markers, end B markers, radius mm) of the default body capsules.
WALKING2_CAPSULES: list[tuple[list[str], list[str], float]] = [
    (["RFHD", "LFHD", "RBHD", "LBHD"], ["RFHD", "LFHD", "RBHD", "LBHD"], 100.0),
    (["C7", "CLAV"], ["LASI", "RASI", "LPSI", "RPSI"], 130.0),
    (["LASI", "LPSI"], ["RASI", "RPSI"], 100.0),
    *_side("L"),
    *_side("R"),
]


def default_take_path() -> Path:
    """Path of the shipped take."""
    return Path(__file__).resolve().parent / "data" / DEFAULT_TAKE
