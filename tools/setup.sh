#!/usr/bin/env bash
# Idempotent set-up of the workspace from nothing: venv, pinned ROS 2 Jazzy wheels and the rest of
# the lock, the wheels' CMake path repair, a `ros2` command where no ros2cli exists, colcon build.
# Each step is skipped when its inputs have not changed, so a second run takes about a second.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
VENV="$ROOT/.venv"
cd "$ROOT"

say() { printf '[setup] %s\n' "$*"; }
die() { printf '[setup] error: %s\n' "$*" >&2; exit 1; }

# --- tools the build needs ---------------------------------------------------------------------
command -v cmake >/dev/null 2>&1 || die "cmake not found: the interface package (src/aux_msgs) is built with CMake; install it (Debian: apt-get install cmake)"
command -v cc >/dev/null 2>&1 || command -v gcc >/dev/null 2>&1 || die "no C compiler (cc/gcc) found: rosidl generates C code; install one (Debian: apt-get install build-essential)"
command -v c++ >/dev/null 2>&1 || command -v g++ >/dev/null 2>&1 || die "no C++ compiler (c++/g++) found: rosidl generates C++ type support; install one (Debian: apt-get install g++)"
PY=""
for cand in python3.11 python3; do
  if command -v "$cand" >/dev/null 2>&1 && "$cand" -c 'import sys; sys.exit(0 if sys.version_info[:2] == (3, 11) else 1)' 2>/dev/null; then
    PY=$(command -v "$cand"); break
  fi
done
[ -n "$PY" ] || die "Python 3.11 not found: the ROS 2 Jazzy wheels are built for CPython 3.11 only"

# --- virtual environment -----------------------------------------------------------------------
if [ ! -x "$VENV/bin/python" ]; then
  say "creating virtual environment at .venv"
  "$PY" -m venv "$VENV"
fi
req_hash=$(cat requirements.txt constraints.txt | sha256sum | cut -d' ' -f1)
if [ "$(cat "$VENV/.aux-req-hash" 2>/dev/null)" != "$req_hash" ]; then
  say "installing the pinned packages (requirements.txt, constraints.txt); about a minute"
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r requirements.txt -c constraints.txt \
    2> >(grep -v "is ignored: it is neither a file nor a directory" >&2)
  echo "$req_hash" > "$VENV/.aux-req-hash"
  rm -f "$VENV/.aux-cmake-fixed"
fi

# --- repair the wheels' build-host paths in exported CMake files -------------------------------
"$VENV/bin/python" tools/fix_wheel_cmake.py "$VENV"

# --- a `ros2` command when no real ros2cli is there --------------------------------------------
"$VENV/bin/python" tools/install_ros2_shim.py "$VENV"

# --- build the workspace -----------------------------------------------------------------------
# Every source file counts (colcon copies Python sources into build/, so an edit needs a rebuild).
src_hash=$( (find src colcon.meta -type f -not -path '*/__pycache__/*' -printf '%p %s %T@\n' | sort; echo "$VENV") \
  | sha256sum | cut -d' ' -f1)
if [ "$(cat "$ROOT/install/.aux-src-hash" 2>/dev/null)" != "$src_hash" ] || [ ! -f "$ROOT/install/setup.bash" ]; then
  say "building the workspace with colcon"
  mkdir -p "$ROOT/log"
  # Links to files since moved or deleted (symlink install) would fail the build: drop them.
  [ -d "$ROOT/build" ] && find "$ROOT/build" "$ROOT/install" -xtype l -delete 2>/dev/null || true
  (
    export VIRTUAL_ENV="$VENV" PATH="$VENV/bin:$PATH"
    export AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV"
    unset COLCON_PREFIX_PATH
    colcon --log-base "$ROOT/log" build --base-paths src --build-base "$ROOT/build" --install-base "$ROOT/install" \
      --symlink-install --metas "$ROOT/colcon.meta" --event-handlers console_cohesion+ \
      --cmake-args -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF
  ) > "$ROOT/log/setup-build.txt" 2>&1 || { mkdir -p log; tail -40 "$ROOT/log/setup-build.txt" >&2; die "colcon build failed (full log: log/setup-build.txt)"; }
  echo "$src_hash" > "$ROOT/install/.aux-src-hash"
fi
say "ready: source ./env.sh to use the workspace"
