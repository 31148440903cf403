#!/usr/bin/env bash
# Installs the Debian 12 packages taxirl builds and tests with, only when one is missing.
set -euo pipefail

packages=(
  cmake ninja-build g++ pkg-config clang-format ccache
  libzmq3-dev cppzmq-dev libprotobuf-dev protobuf-compiler libeigen3-dev
  libspdlog-dev libcli11-dev libgtest-dev libgmock-dev googletest libbenchmark-dev
  nlohmann-json3-dev libcpp-httplib-dev libjs-chart.js
  pybind11-dev python3-dev python3-numpy
  # taxi plot: gnuplot for .svg and .png.
  gnuplot-nox
  "$@"
)
# The Python module's test runner and the deploy tests' tools (tests/deploy);
# TAXIRL_DEPS=build (the image's build stage) skips them.
[ "${TAXIRL_DEPS:-all}" = build ] ||
  packages+=(python3-pytest docker-compose yamllint python3-kubernetes)
# The dashboard's tests: a real browser and Prometheus's own checker (promtool).
[ "${TAXIRL_DEPS:-all}" = build ] || packages+=(chromium prometheus)
# The fuzz targets of tests/ci-stages.sh: clang, its libFuzzer and the sanitizer runtime
# (ASan and UBSan) the fuzz build links.
[ "${TAXIRL_DEPS:-all}" = build ] || packages+=(clang-16 libfuzzer-16-dev libclang-rt-16-dev)

missing=()
for package in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q 'install ok installed' ||
    missing+=("$package")
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "installing Debian packages: ${missing[*]}"
if [ "$(id -u)" -ne 0 ]; then
  echo "error: these packages are missing and installing them needs root: ${missing[*]}" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -q
apt-get install -y -q --no-install-recommends "${missing[@]}"
