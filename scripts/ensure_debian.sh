#!/usr/bin/env bash
# Ensure Debian packages are present. Each argument is PACKAGE:EVIDENCE where EVIDENCE is either
# an absolute path that must exist or a shared-library soname that ldconfig must know; a bare
# PACKAGE is checked with dpkg-query.
# As root, missing packages are installed with apt-get; otherwise we stop and say what to run.
set -euo pipefail
missing=()
for spec in "$@"; do
    pkg="${spec%%:*}"
    evidence="${spec#*:}"
    if [[ "$spec" != *:* ]]; then
        dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "ok installed" && continue
    elif [[ "$evidence" == /* ]]; then
        [[ -e "$evidence" ]] && continue
    else
        # not grep -q: it would quit at the first match and, under pipefail, ldconfig's SIGPIPE
        # (once its listing outgrows the pipe buffer) would count a present library as missing
        /sbin/ldconfig -p 2>/dev/null | grep -F "$evidence" >/dev/null && continue
    fi
    missing+=("$pkg")
done
if [[ ${#missing[@]} -eq 0 ]]; then
    exit 0
fi
if [[ $(id -u) -eq 0 ]] && command -v apt-get >/dev/null; then
    echo "installing Debian packages: ${missing[*]}"
    DEBIAN_FRONTEND=noninteractive apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
else
    echo "error: missing Debian packages: ${missing[*]}" >&2
    echo "run:   sudo apt-get install -y ${missing[*]}" >&2
    exit 1
fi
