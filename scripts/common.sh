# Shared by scripts/demo and scripts/test: install what is missing, build the catkin workspace.
# Sourced, not executed. Sets REPO, BUILD.
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# Plain CMake on the package (no catkin workspace): the devel space lands in $BUILD/devel.
# Not named build/: rosrun ignores executables under <package>/build/. And no catkin workspace
# symlinking the repository: it would contain itself, which confuses rosrun's search.
BUILD="${WBS_BUILD_DIR:-$REPO/ws}"
# pyenv's python3 shim must not shadow Debian's python3 (catkin_pkg lives there).
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:$PATH"
export ROS_HOME="${ROS_HOME:-$REPO/.ros_home}"
mkdir -p "$ROS_HOME/log"

WBS_APT_PACKAGES=(
  build-essential cmake ccache libgtest-dev valgrind
  ros-base-dev rosbash python3-rostest python3-sensor-msgs python3-stereo-msgs python3-nav-msgs
  libcv-bridge-dev libcamera-calibration-parsers-dev libopencv-dev libeigen3-dev libceres-dev
  libjsoncpp-dev libpcl-dev libgdal-dev libnodeletlib-dev libnodeletlib-tools libimage-transport-dev libtf2-ros-dev
  libtf2-eigen-dev libdiagnostic-updater-dev libdynamic-reconfigure-config-init-mutex-dev
  python3-dynamic-reconfigure python3-rosbag
)
# scripts/test only: the ml_sgm kernel's NEON build, cross-compiled and run under qemu.
WBS_TEST_APT_PACKAGES=(g++-aarch64-linux-gnu qemu-user-static)

# wbs_install [extra Debian packages...]: WBS_APT_PACKAGES and these, where missing.
wbs_install() {
  local missing=()
  for package in "${WBS_APT_PACKAGES[@]}" "$@"; do
    dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" ||
      missing+=("$package")
  done
  if [ ${#missing[@]} -eq 0 ]; then
    echo "== all $((${#WBS_APT_PACKAGES[@]} + $#)) Debian packages present"
    return
  fi
  echo "== installing ${#missing[@]} missing Debian packages: ${missing[*]}"
  local sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get update -q
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
    "${missing[@]}"
}

wbs_check_hosts() {
  getent hosts localhost >/dev/null || echo "warning: 'localhost' does not resolve; rostest needs it in /etc/hosts" >&2
}

# wbs_build [extra cmake args...]: idempotent; a second run rebuilds only what changed.
# -Werror only where WBS_WERROR=ON (CI sets it); demo and test share one configuration.
wbs_build() {
  cmake -S "$REPO" -B "$BUILD" -DCMAKE_BUILD_TYPE=Release -DWBS_WERROR="${WBS_WERROR:-OFF}" "$@"
  cmake --build "$BUILD" -j2
}
