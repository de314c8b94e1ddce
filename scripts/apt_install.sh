#!/usr/bin/env bash
# Shared by the install_*.sh scripts (sourced, not run): `apt_install NAME PACKAGE...` installs
# Debian packages with apt-get as root or through sudo, waiting up to 5 min for the dpkg lock
# (other installs on a shared machine), or stops with one line saying why it cannot.

apt_install() {
    local name=$1
    shift
    local sudo=()
    if [ "$(id -u)" -ne 0 ]; then
        if ! command -v sudo >/dev/null 2>&1; then
            echo "install_$name: missing, and this user can neither run apt-get nor sudo" >&2
            exit 1
        fi
        sudo=(sudo)
    fi
    local apt=("${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get -o DPkg::Lock::Timeout=300)
    echo "install_$name: installing with apt-get: $*"
    "${apt[@]}" update -qq
    "${apt[@]}" install -y -qq --no-install-recommends "$@" >/dev/null
}
