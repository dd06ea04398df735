#!/usr/bin/env bash
# PostgreSQL for the tracking-server test (tests/test_tracking_server.py): Debian's server
# binaries (initdb, pg_ctl), from the machine's existing apt sources. The test starts its
# own database in a temporary directory; nothing here starts a service. Idempotent; needs
# root (CI and sessions run as root), else it says what is missing and the test is skipped.
set -euo pipefail

if ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1; then
    exit 0
fi
if [ "$(id -u)" != 0 ]; then
    echo "install-postgres: not root, skipping: the tracking-server test needs Debian's" \
         "postgresql (apt install postgresql as root)" >&2
    exit 0
fi
export DEBIAN_FRONTEND=noninteractive
if ! apt-get install -y -q --no-install-recommends postgresql >/dev/null; then
    apt-get update -q >/dev/null
    apt-get install -y -q --no-install-recommends postgresql >/dev/null
fi
ls /usr/lib/postgresql/*/bin/initdb
