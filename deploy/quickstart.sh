#!/usr/bin/env bash
# The README's main job: installs what is missing, builds taxirl, trains an A3C agent on
# Taxi World with a local learner and two worker processes, then shows how good it is: the
# report, the exact score of the saved checkpoint and the learning curves as a page.
# Extra arguments go to `taxi train` (e.g. --game classic, --seed 3).
set -euo pipefail
cd "$(dirname "$0")/.."

TAXIRL_DEPS=build bash deploy/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build build

run="runs/quickstart-$(date -u +%Y%m%dT%H%M%SZ)"
./build/deploy/taxi train --workers 2 --run-dir "$run" "$@"
./build/deploy/taxi eval --checkpoint "$run/checkpoint"
./build/deploy/taxi plot "$run" --out "$run/curves.html"
echo "the run's folder: $run (config, checkpoint, metrics.jsonl, report.json, curves.html)"
