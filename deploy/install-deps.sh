#!/usr/bin/env bash
# Installs the Debian 12 packages taxirl builds and tests with, only when one is missing.
set -euo pipefail

packages=(
  cmake ninja-build g++ pkg-config clang-format
  libzmq3-dev cppzmq-dev libprotobuf-dev protobuf-compiler libeigen3-dev
  libspdlog-dev libcli11-dev libgtest-dev libgmock-dev googletest libbenchmark-dev
  nlohmann-json3-dev
  # taxi plot: the charting library it inlines into the HTML, gnuplot for .svg and .png.
  libjs-chart.js gnuplot-nox
  "$@"
)
# The deploy tests' tools (tests/deploy); TAXIRL_DEPS=build (the image's build stage) skips them.
[ "${TAXIRL_DEPS:-all}" = build ] || packages+=(docker-compose yamllint python3-kubernetes)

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
