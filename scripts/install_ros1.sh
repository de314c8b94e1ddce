#!/usr/bin/env bash
# Install Debian's ROS 1 runtime (Noetic-era) for `vinenav node` and its tests: roscore, rospy,
# rosbag, rostopic, tf2, the message packages the node speaks and std_srvs (its enable service).
# Idempotent: when every package is already installed it only says so and exits at once. apt-get
# waits up to 5 min for the dpkg lock (other installs on a shared machine).
#
# The project's venv does not see Debian's /usr/lib/python3/dist-packages; `vinenav node` appends it
# to its own sys.path (after the venv's packages, so the venv's numpy etc. win) and nothing else does.
set -euo pipefail

PACKAGES=(ros-core python3-rospy python3-rosbag python3-rostopic python3-rosgraph python3-roslib
          python3-tf2-ros python3-tf2-msgs python3-nav-msgs python3-sensor-msgs python3-geometry-msgs
          python3-std-msgs python3-rosgraph-msgs python3-diagnostic-msgs python3-std-srvs)

if dpkg -s "${PACKAGES[@]}" >/dev/null 2>&1; then
    echo "install_ros1: already installed: ROS 1 (rospy $(dpkg-query -W -f='${Version}' python3-rospy))"
    exit 0
fi

# shellcheck source=apt_install.sh
source "$(dirname "$0")/apt_install.sh"
apt_install ros1 "${PACKAGES[@]}"
echo "install_ros1: installed: ROS 1 (rospy $(dpkg-query -W -f='${Version}' python3-rospy))"
