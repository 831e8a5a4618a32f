# Source this file (`source ./env.sh`) to use the workspace: the venv with ROS 2 Jazzy, the built
# packages, and `ros2` (the real ros2cli if installed, otherwise the aux-stack shim for `ros2 run`).
_aux_root=$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)
if [ ! -f "$_aux_root/install/setup.bash" ]; then
  echo "aux-stack: not set up yet; run 'make setup' first" >&2
  return 1 2>/dev/null || exit 1
fi
# shellcheck disable=SC1091
. "$_aux_root/.venv/bin/activate"
case ":${AMENT_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;; *) export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}";; esac
# shellcheck disable=SC1091
. "$_aux_root/install/setup.bash"
# Keep DDS traffic on this machine unless the user asks otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export AUX_STACK_ROOT="$_aux_root"
unset _aux_root
