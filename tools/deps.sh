#!/usr/bin/env bash
# Installs the Debian 12 packages this project builds and tests with, only those missing.
# Sourced by the README's commands; quick (one dpkg-query) when everything is present.
set -euo pipefail

MARG_DEPS=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libgtest-dev libgmock-dev libbenchmark-dev libgpiod-dev zlib1g-dev gnuplot-nox
  gcc-arm-none-eabi libstdc++-arm-none-eabi-newlib libnewlib-arm-none-eabi qemu-system-arm
  socat chromium libjs-three fonts-dejavu-core
  python3 bsdextrautils  # tools/table1; `column` in tools/main-job
  clang libclang-rt-14-dev  # the cores and fixed golden under a second compiler (tools/test-all); libFuzzer + sanitizer runtimes for the `fuzz` preset (tests/fuzz)
  nlohmann-json3-dev     # calibration JSON (marg-calibrate, marg-eval --calibration)
  pybind11-dev python3-dev python3-numpy python3-pytest python3-matplotlib  # the Python module marg, its tests, examples/python
  libsystemd-dev  # sd-bus: marg-recv --ble talks to BlueZ over D-Bus
  dbus-daemon python3-dbus python3-gi  # the BLE tests: a private bus and the stand-in BlueZ
)

marg_install_deps() {
  local missing=()
  for p in "${MARG_DEPS[@]}" "$@"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
      missing+=("$p")
    fi
  done
  if [ ${#missing[@]} -gt 0 ]; then
    echo "deps: installing ${missing[*]}" >&2
    local sudo=""
    [ "$(id -u)" -ne 0 ] && sudo="sudo"
    export DEBIAN_FRONTEND=noninteractive
    $sudo apt-get update -qq
    $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  fi
}
