#!/usr/bin/env bash
# Makes sure YADE (Debian's `yade` package, 2023.02a on bookworm) is installed: installs it with
# apt-get when it is missing and this shell may (root), says what to do otherwise.
set -euo pipefail
if command -v yade >/dev/null 2>&1; then
  yade --version 2>/dev/null | head -n 1
  exit 0
fi
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  echo "YADE is missing: installing Debian's yade package (about a minute)..."
  apt-get update
  DEBIAN_FRONTEND=noninteractive apt-get install -y yade
  yade --version | head -n 1
  exit 0
fi
cat >&2 <<'MSG'
YADE is not installed, and this shell cannot install it (not root, or no apt-get).
On Debian or Ubuntu run:   sudo apt-get update && sudo apt-get install -y yade
Elsewhere, install YADE 2023.02a and put `yade` on PATH (or set DEMPAR_YADE=/path/to/yade).
MSG
exit 1
