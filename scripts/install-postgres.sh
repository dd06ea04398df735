#!/usr/bin/env bash
# PostgreSQL for the tracking-server test (tests/test_tracking_server.py): Debian's server
# binaries (initdb, pg_ctl), from the machine's existing apt sources. The test starts its
# own database in a temporary directory; nothing here starts a service. Idempotent; needs
# root (CI and sessions run as root), else it says what is missing and the test is skipped.
set -euo pipefail
. "$(dirname "$0")/apt.sh"

if ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1; then
    exit 0
fi
root_or_skip install-postgres "the tracking-server test needs Debian's postgresql (apt install postgresql as root)"
apt_install postgresql
ls /usr/lib/postgresql/*/bin/initdb
