#!/usr/bin/env bash
# Builds taxirl (warnings are errors), checks the formatting and runs every test. The
# README's test command.
# Under CI (CI=true), or with TAXIRL_FULL_TEST=1, it also runs the stages only CI needs:
#   - the portable build (-DTAXIRL_NATIVE=OFF, what the Docker image ships) and the whole
#     suite again on it, so the native and the portable instruction sets are both tested;
#   - the real container test (deploy/container-test.sh: Docker image, docker-compose with
#     scaling), which skips itself with a message where dockerd cannot start;
#   - the service tests under ThreadSanitizer, each libFuzzer target for 45 s and the whole
#     suite under AddressSanitizer + UndefinedBehaviorSanitizer (tests/ci-stages.sh).
set -euo pipefail
cd "$(dirname "$0")/.."

full=0
{ [ "${CI:-}" = true ] || [ "${TAXIRL_FULL_TEST:-0}" = 1 ]; } && full=1

stage() { printf '\n=== %s (%s)\n' "$1" "$(date -u +%H:%M:%S)"; }

# Builds into $1 with the extra CMake arguments that follow, then runs the whole suite there.
build_and_test() {
  local dir=$1
  shift
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release -DTAXIRL_WERROR=ON "$@"
  cmake --build "$dir"
  ctest --test-dir "$dir" --output-on-failure --timeout 600 -j2
}

stage "dependencies"
bash deploy/install-deps.sh
# ccache (a dependency) keeps the compiled objects of earlier runs on this machine in one
# folder; paths are taken relative to the checkout, so a fresh clone elsewhere hits too.
# CMake reads the launcher from the environment for every build below, presets included.
export CCACHE_DIR=${CCACHE_DIR:-/var/cache/taxirl-ccache} CCACHE_BASEDIR=$PWD
export CMAKE_CXX_COMPILER_LAUNCHER=ccache CMAKE_C_COMPILER_LAUNCHER=ccache
stage "format"
bash tests/check-format.sh
python3 tests/check-function-length.py
stage "native build and tests"
build_and_test build

if [ "$full" = 1 ]; then
  stage "portable build and tests (-DTAXIRL_NATIVE=OFF)"
  build_and_test build-portable -DTAXIRL_NATIVE=OFF -DTAXIRL_BUILD_BENCH=OFF
  stage "container test"
  bash deploy/container-test.sh
fi
if [ "$full" = 1 ]; then
  stage "TSan service tests, fuzzing, the whole suite under ASan+UBSan"
  STAGES="tsan fuzz asan" bash tests/ci-stages.sh
fi
stage "done"
