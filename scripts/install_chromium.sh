#!/usr/bin/env bash
# Install Debian's headless-capable Chromium (/usr/bin/chromium) for the report's browser test.
# Idempotent: when chromium is already installed it only says so and exits at once.
set -euo pipefail

if command -v chromium >/dev/null 2>&1; then
    echo "install_chromium: already installed: $(chromium --version 2>/dev/null || echo chromium)"
    exit 0
fi

if [ "$(id -u)" -eq 0 ]; then
    SUDO=()
elif command -v sudo >/dev/null 2>&1; then
    SUDO=(sudo)
else
    echo "install_chromium: chromium is missing and this user can neither run apt-get nor sudo" >&2
    exit 1
fi

echo "install_chromium: installing Debian's chromium with apt-get"
"${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -qq
"${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
    chromium >/dev/null
echo "install_chromium: installed: $(chromium --version 2>/dev/null || echo chromium)"
