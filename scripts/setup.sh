#!/usr/bin/env bash
# Idempotent set-up of the Compass development environment in .venv (Python 3.11, no apt ROS needed).
#  1. Debian packages open3d needs (libusb-1.0-0), only when missing.
#  2. .venv with the pinned packages of requirements.lock (torch==2.13.0 CPU, ros-jazzy-* wheels, ...).
#  3. The CMake include-path fix-up of the ROS wheels (their exported targets hard-code the builder's Python paths).
#  4. compass_msgs built with CMake into the venv prefix (the venv is the ament prefix).
#  5. compass_common, compass_perception, compass_grasp and compass_bringup installed editable.
# Each step is skipped when its inputs have not changed since it last ran (stamps in .venv/.compass/).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
VENV=$ROOT/.venv
STAMPS=$VENV/.compass
PY=${PYTHON:-python3.11}
command -v "$PY" >/dev/null || PY=python3

hash_of() { cat "$@" | sha256sum | cut -c1-16; }
stamp_ok() { [ -f "$STAMPS/$1" ] && [ "$(cat "$STAMPS/$1")" = "$2" ]; }
stamp_set() { mkdir -p "$STAMPS"; echo "$2" > "$STAMPS/$1"; }

# 1. Debian packages
if ! ldconfig -p | grep -q 'libusb-1.0.so.0'; then
  echo "[setup] installing Debian package libusb-1.0-0 (open3d needs it)"
  SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo
  $SUDO apt-get update -qq && $SUDO apt-get install -y -qq libusb-1.0-0 >/dev/null
fi

# 2. venv and pinned packages
if [ ! -x "$VENV/bin/python" ]; then
  echo "[setup] creating $VENV"
  "$PY" -m venv "$VENV"
fi
REQ_HASH=$(hash_of requirements.lock)
if ! stamp_ok requirements "$REQ_HASH"; then
  echo "[setup] installing pinned packages (requirements.lock); first run takes a few minutes"
  "$VENV/bin/pip" install -q --upgrade pip==26.3
  # torch first and alone: it must be the local CPU build, never a CUDA build pulled by a dependency.
  "$VENV/bin/pip" install -q "$(grep '^torch==' requirements.lock)"
  "$VENV/bin/pip" install -q -r requirements.lock
  stamp_set requirements "$REQ_HASH"
fi

# 3. CMake fix-up: exported targets of the ROS wheels hard-code the wheel builder's Python paths.
PYINC=$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
NPINC=$("$VENV/bin/python" -c 'import numpy; print(numpy.get_include())')
{ grep -l '/opt/python/cp311-cp311' "$VENV"/share/*/cmake/export_*__rosidl_generator_pyExport.cmake 2>/dev/null || true; } \
  | while read -r f; do
      sed -i -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#$NPINC#g" \
             -e "s#/opt/python/cp311-cp311/include/python3.11#$PYINC#g" "$f"
    done

# 4. compass_msgs into the venv prefix
MSG_HASH=$(hash_of src/compass_msgs/CMakeLists.txt src/compass_msgs/package.xml src/compass_msgs/msg/* src/compass_msgs/srv/*)
if ! stamp_ok compass_msgs "$MSG_HASH" || ! "$VENV/bin/python" -c 'import compass_msgs.msg' 2>/dev/null; then
  echo "[setup] building compass_msgs into $VENV"
  BUILD=$ROOT/build/compass_msgs
  rm -rf "$BUILD"; mkdir -p "$ROOT/build"
  (
    export AMENT_PREFIX_PATH=$VENV CMAKE_PREFIX_PATH=$VENV PATH=$VENV/bin:$PATH
    cmake -S src/compass_msgs -B "$BUILD" -DCMAKE_INSTALL_PREFIX="$VENV" -DBUILD_TESTING=OFF \
      -DPython3_EXECUTABLE="$VENV/bin/python" -DPython3_FIND_VIRTUALENV=ONLY >"$BUILD.log" 2>&1 \
      && cmake --build "$BUILD" -j2 >>"$BUILD.log" 2>&1 \
      && cmake --install "$BUILD" >>"$BUILD.log" 2>&1
  ) || { echo "[setup] compass_msgs build failed; see $BUILD.log" >&2; tail -30 "$BUILD.log" >&2; exit 1; }
  stamp_set compass_msgs "$MSG_HASH"
fi

# 5. the Python packages, editable
PKG_HASH=$(hash_of src/compass_common/setup.py src/compass_perception/setup.py src/compass_grasp/setup.py \
  src/compass_bringup/setup.py)
if ! stamp_ok packages "$PKG_HASH" || ! "$VENV/bin/python" -c 'import compass_common' 2>/dev/null; then
  echo "[setup] installing compass_common, compass_perception, compass_grasp and compass_bringup (editable)"
  "$VENV/bin/pip" install -q --no-deps --no-build-isolation -e src/compass_common -e src/compass_perception \
    -e src/compass_grasp -e src/compass_bringup
  stamp_set packages "$PKG_HASH"
fi
echo "[setup] ready: $VENV"
