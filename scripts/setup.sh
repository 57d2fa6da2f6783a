#!/usr/bin/env bash
# Set up riga in ./.venv on a fresh Debian machine (Python 3.11).
# Order matters: the CPU PyTorch wheel first, so nothing later pulls a CUDA build.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ "$(uname -s)" = Linux ] && ! ldconfig -p 2>/dev/null | grep -q libusb-1.0.so.0; then
  # open3d-cpu needs libusb at import time
  if command -v apt-get >/dev/null; then
    SUDO=""; [ "$(id -u)" = 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq && $SUDO apt-get install -y -qq libusb-1.0-0 >/dev/null
  else
    echo "warning: libusb-1.0 is missing; install it for Open3D" >&2
  fi
fi
# Headless Chromium only for the browser test of the HTML view (tests/test_viz_html.py):
# installed when CI is set or RIGA_CHROMIUM=1; elsewhere that test skips and says why.
want_chromium=0
case "${CI:-}" in ""|false|0) ;; *) want_chromium=1 ;; esac
[ "${RIGA_CHROMIUM:-}" = 1 ] && want_chromium=1
if [ "$want_chromium" = 1 ] && ! command -v chromium >/dev/null && ! command -v chromium-browser >/dev/null; then
  if command -v apt-get >/dev/null; then
    SUDO=""; [ "$(id -u)" = 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq chromium >/dev/null
  else
    echo "warning: CI/RIGA_CHROMIUM asks for headless Chromium, but there is no apt-get: install chromium" >&2
  fi
fi
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip 2>&1 | grep -v "^WARNING: Location" || true
.venv/bin/python -m pip install -q "torch==2.13.0" 2>&1 | grep -v "^WARNING: Location" || true
.venv/bin/python -m pip install -q -e ".[dev,cluster,survey]" 2>&1 | grep -v "^WARNING: Location" || true
.venv/bin/python -c "import torch, open3d, riga, ray, laspy, lazrs, pye57; print('riga', riga.__version__, '| torch', torch.__version__, '| open3d', open3d.__version__, '| ray', ray.__version__, '| laspy', laspy.__version__)"
