#!/usr/bin/env bash
# Installs everything the project needs into .venv/ (idempotent: skips what is already done).
#   1. a Python 3.11 venv with the pinned packages of requirements.lock (ROS 2 Kilted wheels, numpy, ...)
#   2. mends the ROS wheels' exported CMake files (they name the wheel builder's Python paths)
#   3. builds msgs/ (hmr_msgs, and the vendored rosbag2_interfaces: the player's services) with colcon, merged into the venv prefix so no sourcing is needed
#   4. installs hmr_runtime, sim_nodes, control_nodes and the hmr CLI as editable packages
#   5. pins OpenBLAS's kernel and numpy's SIMD loops (bit for bit the same on every x86_64 AVX2 host)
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
ln -sfn ../../msgs/rosbag2_interfaces ros_ws/src/rosbag2_interfaces  # (vendored: the player's services)

want=$(stamp msgs/package.xml msgs/CMakeLists.txt msgs/msg/*.msg msgs/rosbag2_interfaces/package.xml \
  msgs/rosbag2_interfaces/CMakeLists.txt msgs/rosbag2_interfaces/srv/*.srv)
if [ "$(cat "$VENV/.hmr-msgs" 2>/dev/null)" != "$want" ]; then
  echo "bootstrap: building msgs/ (hmr_msgs, rosbag2_interfaces) with colcon"
  (
    cd ros_ws
    export AMENT_PREFIX_PATH=$VENV CMAKE_PREFIX_PATH=$VENV PATH=$VENV/bin:$PATH
    # (from scratch: a build directory of other interface files keeps generated code of the old ones)
    rm -rf build/hmr_msgs build/rosbag2_interfaces "$VENV"/lib/python3.11/site-packages/hmr_msgs
    "$VENV/bin/colcon" --log-base build/log build --base-paths src --packages-select hmr_msgs rosbag2_interfaces --build-base build \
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
# 5. The same floating-point code paths on every x86_64 host with AVX2 and FMA (the digests are bit
# for bit): OpenBLAS picks its kernels by CPU (SkylakeX on an Intel AVX-512 host, others on an AMD
# one) and numpy its SIMD loops (AVX-512 or AVX2 exp, log, power), and the Kalman filter's and the
# integrators' results then differ in their last bits between machines. Pinned to OpenBLAS's
# Haswell kernels and numpy's AVX2 loops - only where the CPU has them (a forced kernel the CPU
# lacks would be an illegal instruction); elsewhere (no AVX2, not x86_64) nothing is pinned and the
# digests may differ in their last bits. A .pth line runs at every start of the venv's interpreter,
# before numpy loads; a value already set in the environment is kept.
SITE=$("$VENV/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
echo 'import os; _f = set(open("/proc/cpuinfo").read().split()) if os.path.isfile("/proc/cpuinfo") else set(); ("avx2" in _f and "fma" in _f) and os.environ.setdefault("OPENBLAS_CORETYPE", "Haswell"); "avx512f" in _f and os.environ.setdefault("NPY_DISABLE_CPU_FEATURES", "X86_V4 AVX512_ICL AVX512_SPR"); del _f' \
  > "$SITE/hmr_blas_kernel.pth"
"$VENV/bin/python" -c "import rclpy, hmr_msgs.msg, rosbag2_interfaces.srv, hmr_runtime, sim_nodes, control_nodes, hmr" \
  || { echo "bootstrap: import check failed" >&2; exit 1; }
