# source scripts/env.sh: a shell where rosrun / roslaunch wide_baseline_stereo work
# (after scripts/demo or scripts/test has built the workspace).
_wbs_repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_wbs_build="${WBS_BUILD_DIR:-$_wbs_repo/ws}"
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:$PATH"
export ROS_HOME="${ROS_HOME:-$_wbs_repo/.ros_home}"
mkdir -p "$ROS_HOME/log"
if [ -f "$_wbs_build/devel/setup.bash" ]; then
  # shellcheck disable=SC1091
  source "$_wbs_build/devel/setup.bash"
else
  echo "env.sh: $_wbs_build/devel/setup.bash not found; run scripts/demo or scripts/test first" >&2
fi
unset _wbs_repo _wbs_build
