#!/usr/bin/env bash
# open3d's wheel links libusb-1.0 (for RealSense support) and libgomp; a bare Debian lacks the
# first. The Node.js client's test needs node and npm; with --browser (make test), the viewer's
# tests need Debian's Chromium and its driver. Install what is missing; quiet when everything
# is present.
set -euo pipefail
missing=()
# grep without -q: with pipefail, -q's early exit kills ldconfig with SIGPIPE and a library
# that is there reads as missing (and apt ran on every make).
libs=$(ldconfig -p)
grep 'libusb-1.0.so.0' <<<"$libs" >/dev/null || missing+=(libusb-1.0-0)
grep 'libgomp.so.1' <<<"$libs" >/dev/null || missing+=(libgomp1)
command -v node >/dev/null || missing+=(nodejs)
command -v npm >/dev/null || missing+=(npm)
if [ "${1:-}" = "--browser" ]; then
  command -v chromium >/dev/null || missing+=(chromium)
  command -v chromedriver >/dev/null || missing+=(chromium-driver)
fi
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing system libraries: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi
