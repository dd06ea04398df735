# Shared by the install scripts (sourced, not run): Debian packages from the machine's own
# apt sources, as root; without root, say what is missing and skip (exit 0).

# root_or_skip NAME WHAT: continue only as root, else say "NAME: not root, skipping: WHAT".
root_or_skip() {
    if [ "$(id -u)" != 0 ]; then
        echo "$1: not root, skipping: $2" >&2
        exit 0
    fi
}

# apt_install PACKAGE...: install them, refreshing the package lists only if that fails.
apt_install() {
    export DEBIAN_FRONTEND=noninteractive
    if ! apt-get install -y -q --no-install-recommends "$@" >/dev/null; then
        apt-get update -q >/dev/null
        apt-get install -y -q --no-install-recommends "$@" >/dev/null
    fi
}
