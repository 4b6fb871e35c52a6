#!/bin/bash
# The main job on the embedded default: install what is missing, build
# (release preset), then run the demo (tools/demo.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release
bash tools/demo.sh
