#!/usr/bin/env bash
# A browser for the MLflow UI test (tests/test_mlflow_ui.py): Debian's chromium and its
# chromedriver, from the machine's existing apt sources (no pip package ships a browser).
# Idempotent; needs root (CI and sessions run as root), else it says what is missing and
# the UI test is skipped.
set -euo pipefail
. "$(dirname "$0")/apt.sh"

if command -v chromium >/dev/null 2>&1 && command -v chromedriver >/dev/null 2>&1; then
    exit 0
fi
root_or_skip install-browser "the MLflow UI test needs chromium and chromium-driver (apt install chromium chromium-driver as root)"
apt_install chromium chromium-driver
chromium --version
