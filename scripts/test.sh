#!/usr/bin/env sh
# The whole test suite on a fresh machine: system tools, the package with its test extras, pytest.
set -eu
cd "$(dirname "$0")/.."
if ! command -v arm-none-eabi-gcc >/dev/null 2>&1 || ! command -v cmake >/dev/null 2>&1 \
    || ! command -v qemu-system-arm >/dev/null 2>&1; then
    # Debian's cross compiler for the Cortex-M4 build test, cmake for the emitted CMakeLists and
    # qemu-system-arm for the benchmark's instruction count of the Cortex-M4 control step
    if [ "$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends \
        gcc-arm-none-eabi libnewlib-arm-none-eabi cmake qemu-system-arm >/dev/null
fi
python3 -m pip install --quiet -e ".[test]"
# on every core (pytest-xdist); a file's tests stay on one worker, so that the arms a file builds
# once (its module fixtures) are built once, and the compiled libraries are shared by the cache
python3 -m pytest -q -n auto --dist loadfile "$@"
