#!/usr/bin/env bash
# Builds taxirl (warnings are errors) and runs every test. The README's test command.
# Under CI (CI=true), or with TAXIRL_CONTAINER_TEST=1, it also runs the real container test
# (deploy/container-test.sh: Docker image, docker-compose with scaling), which skips itself
# with a message where dockerd cannot start.
set -euo pipefail
cd "$(dirname "$0")/.."

bash deploy/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DTAXIRL_WERROR=ON
cmake --build build
ctest --test-dir build --output-on-failure --timeout 600 -j2

if [ "${CI:-}" = true ] || [ "${TAXIRL_CONTAINER_TEST:-0}" = 1 ]; then
  bash deploy/container-test.sh
fi
if [ "${CI:-}" = true ]; then bash tests/ci-stages.sh; fi  # sanitizers, fuzzing (issue 11)
