#!/usr/bin/env bash
# Vulkan for SAPIEN/ManiSkill3 on a machine without a GPU: Mesa's lavapipe (CPU Vulkan).
# Debian 12's own Mesa (22.x) does not work with SAPIEN 3; bookworm-backports' 25.x does.
# The backports source is derived from this machine's existing Debian apt source (its
# mirror), never written in by hand. Idempotent; needs root (CI and sessions run as root).
set -euo pipefail
. "$(dirname "$0")/apt.sh"

have_lavapipe() {
    ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1 &&
        dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null | grep -qv '^22\.'
}

if have_lavapipe; then
    exit 0
fi
root_or_skip install-vulkan "sim=maniskill will not run until Mesa's lavapipe >= 24 is installed (run this script as root)"

codename=$(. /etc/os-release && echo "${VERSION_CODENAME:-}")
if [ -z "$codename" ]; then
    echo "install-vulkan: cannot tell the Debian release from /etc/os-release" >&2
    exit 1
fi

# The first Debian archive URI of the existing sources (deb822 or one-line format).
mirror=""
for f in /etc/apt/sources.list.d/*.sources; do
    [ -f "$f" ] || continue
    mirror=$(awk -v c="$codename" '
        /^URIs:/ {u=$2} /^Suites:/ {for (i=2;i<=NF;i++) if ($i==c && u !~ /security/) {print u; exit}}
        /^$/ {u=""}' "$f")
    [ -n "$mirror" ] && break
done
if [ -z "$mirror" ] && [ -f /etc/apt/sources.list ]; then
    mirror=$(awk -v c="$codename" '$1=="deb" && $3==c && $2 !~ /security/ {print $2; exit}' \
        /etc/apt/sources.list)
fi
if [ -z "$mirror" ]; then
    echo "install-vulkan: no Debian '$codename' source found in /etc/apt to derive backports from" >&2
    exit 1
fi

list=/etc/apt/sources.list.d/harness-backports.sources
if [ ! -f "$list" ]; then
    printf 'Types: deb\nURIs: %s\nSuites: %s-backports\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' \
        "$mirror" "$codename" > "$list"
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq -t "${codename}-backports" mesa-vulkan-drivers libvulkan1 >/dev/null
have_lavapipe || { echo "install-vulkan: lavapipe still missing after install" >&2; exit 1; }
