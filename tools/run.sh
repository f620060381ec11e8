#!/usr/bin/env bash
# The main job: set up if needed, then run the realtime studio on its embedded simulated default
# (six pan-tilt cameras behind simulated Modbus motor drivers on 127.0.0.1, the bundled real
# walking take, 20 s), which prints a live status line and its report. Extra arguments go to
# ptmocap-studio (see ptmocap-studio --help).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh >&2
exec .venv/bin/ptmocap-studio "$@"
