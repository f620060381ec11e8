#!/usr/bin/env bash
# The main job: set up if needed, then run ptmocap on its embedded simulated default.
# Until the realtime studio lands this is the smoke run: a real take projected into the default
# six-camera studio, with a summary. Extra arguments go to the command.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh >&2
exec .venv/bin/ptmocap smoke "$@"
