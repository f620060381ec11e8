#!/usr/bin/env python3
"""Solve: the same as `ptmocap calibrate pantilt` (all arguments are passed through), e.g.

    python calib/solve.py --observations obs.csv --init studio.yaml --all -o calibrated.yaml \
        --report report.txt --plots plots/
"""

from __future__ import annotations

import sys

from ptmocap.cli import main

if __name__ == "__main__":
    sys.exit(main(["calibrate", "pantilt", *sys.argv[1:]]))
