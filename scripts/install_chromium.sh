#!/usr/bin/env bash
# Install Debian's headless-capable Chromium (/usr/bin/chromium) for the report's browser test.
# Idempotent: when chromium is already installed it only says so and exits at once.
set -euo pipefail

if command -v chromium >/dev/null 2>&1; then
    echo "install_chromium: already installed: $(chromium --version 2>/dev/null || echo chromium)"
    exit 0
fi

# shellcheck source=apt_install.sh
source "$(dirname "$0")/apt_install.sh"
apt_install chromium chromium
echo "install_chromium: installed: $(chromium --version 2>/dev/null || echo chromium)"
