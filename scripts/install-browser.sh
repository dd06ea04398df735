#!/usr/bin/env bash
# A browser for the MLflow UI test (tests/test_mlflow_ui.py): Debian's chromium and its
# chromedriver, from the machine's existing apt sources (no pip package ships a browser).
# Idempotent; needs root (CI and sessions run as root), else it says what is missing and
# the UI test is skipped.
set -euo pipefail

if command -v chromium >/dev/null 2>&1 && command -v chromedriver >/dev/null 2>&1; then
    exit 0
fi
if [ "$(id -u)" != 0 ]; then
    echo "install-browser: not root, skipping: the MLflow UI test needs chromium and" \
         "chromium-driver (apt install chromium chromium-driver as root)" >&2
    exit 0
fi
export DEBIAN_FRONTEND=noninteractive
if ! apt-get install -y -q --no-install-recommends chromium chromium-driver >/dev/null; then
    apt-get update -q >/dev/null
    apt-get install -y -q --no-install-recommends chromium chromium-driver >/dev/null
fi
chromium --version
