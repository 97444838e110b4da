#!/usr/bin/env bash
# Installs everything the project needs into .venv/ (idempotent: skips what is already done).
#   1. a Python 3.11 venv with the pinned packages of requirements.lock (ROS 2 Kilted wheels, numpy, ...)
#   2. mends the ROS wheels' exported CMake files (they name the wheel builder's Python paths)
#   3. builds msgs/ (hmr_msgs) with colcon, merged into the venv prefix so no sourcing is needed
#   4. installs hmr_runtime, sim_nodes, control_nodes and the hmr CLI as editable packages
#   5. pins OpenBLAS's kernel (results bit for bit the same on every x86_64 host)
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
VENV=$ROOT/.venv
PY=${PYTHON:-python3.11}
command -v "$PY" >/dev/null 2>&1 || PY=python3
"$PY" -c 'import sys; sys.exit(0 if sys.version_info[:2] == (3, 11) else 1)' || {
  echo "bootstrap: Python 3.11 is required (the ROS 2 Kilted wheels are cp311); found $("$PY" --version 2>&1)" >&2; exit 2; }

stamp() { sha256sum "$@" | sha256sum | cut -c1-16; }

if [ ! -x "$VENV/bin/python" ]; then
  echo "bootstrap: creating $VENV"
  "$PY" -m venv "$VENV"
fi

want=$(stamp requirements.lock)
if [ "$(cat "$VENV/.hmr-requirements" 2>/dev/null)" != "$want" ]; then
  echo "bootstrap: installing pinned packages (requirements.lock)"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check pip==25.3
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check -r requirements.lock
  echo "$want" > "$VENV/.hmr-requirements"
  rm -f "$VENV/.hmr-msgs"
fi

# The wheels were built in a manylinux container; their exported CMake config hard-codes its paths.
INC=$("$VENV/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['include'])")
NPI=$("$VENV/bin/python" -c "import numpy; print(numpy.get_include())")
{ grep -rl "/opt/python/cp311-cp311" "$VENV"/share/*/cmake 2>/dev/null || true; } | xargs -r sed -i \
  -e "s#/opt/python/cp311-cp311/include/python3.11#$INC#g" \
  -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#$NPI#g"

# The colcon workspace: every package of the graph (`colcon list --base-paths ros_ws/src` shows them).
mkdir -p ros_ws/src ros_ws/build
for p in msgs runtime sim_nodes control_nodes; do ln -sfn "../../$p" "ros_ws/src/$p"; done

want=$(stamp msgs/package.xml msgs/CMakeLists.txt msgs/msg/*.msg msgs/srv/*.srv)
if [ "$(cat "$VENV/.hmr-msgs" 2>/dev/null)" != "$want" ]; then
  echo "bootstrap: building msgs/ (hmr_msgs) with colcon"
  (
    cd ros_ws
    export AMENT_PREFIX_PATH=$VENV CMAKE_PREFIX_PATH=$VENV PATH=$VENV/bin:$PATH
    "$VENV/bin/colcon" --log-base build/log build --base-paths src --packages-select hmr_msgs --build-base build \
      --install-base "$VENV" --merge-install \
      --cmake-args -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF \
      > build/colcon.log 2>&1 || { tail -40 build/colcon.log >&2; echo "bootstrap: colcon build failed (ros_ws/build/colcon.log)" >&2; exit 1; }
  )
  echo "$want" > "$VENV/.hmr-msgs"
fi

want=$(stamp pyproject.toml runtime/setup.py sim_nodes/setup.py control_nodes/setup.py)
if [ "$(cat "$VENV/.hmr-packages" 2>/dev/null)" != "$want" ]; then
  echo "bootstrap: installing hmr_runtime, sim_nodes, control_nodes, hmr (editable)"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation \
    -e runtime -e sim_nodes -e control_nodes -e .
  echo "$want" > "$VENV/.hmr-packages"
fi
# 5. One BLAS kernel on every x86_64 host: OpenBLAS picks its kernels by CPU (SkylakeX on an Intel
# AVX-512 host, others on an AMD one), and the Kalman filter's and the integrators' matrix products
# then differ in their last bits between machines - the bit-exact digests with them. Haswell's
# (AVX2 + FMA) runs on every x86_64 server CPU of the last decade. Set at every interpreter start of
# the venv (a .pth line runs before numpy loads OpenBLAS); a value already set is kept.
SITE=$("$VENV/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
echo 'import os; os.uname().machine == "x86_64" and os.environ.setdefault("OPENBLAS_CORETYPE", "Haswell")' \
  > "$SITE/hmr_blas_kernel.pth"
"$VENV/bin/python" -c "import rclpy, hmr_msgs.msg, hmr_runtime, sim_nodes, control_nodes, hmr" \
  || { echo "bootstrap: import check failed" >&2; exit 1; }
