#!/usr/bin/env bash
# System packages the test suite needs beyond the venv (idempotent; run as root in CI).
#
# - docker-compose (Debian's 1.29 package): a real compose implementation, used by
#   tests/integration/compose to validate docker-compose.yml (`docker-compose config`)
#   and to resolve it for the compose-driven process test. No Docker engine is needed.
#   It brings /usr/bin/python3 with python3-yaml, which the test uses to read the
#   resolved file.
# - gcc: compiles the C round-trip test of the bus header (tests/integration/bus).
set -euo pipefail

missing=()
command -v docker-compose >/dev/null 2>&1 || missing+=(docker-compose)
command -v gcc >/dev/null 2>&1 || missing+=(gcc)
if [ ${#missing[@]} -eq 0 ]; then
    echo "install-test-deps: nothing to install (docker-compose, gcc present)"
    exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
    echo "install-test-deps: need root to apt-get install ${missing[*]}" >&2
    exit 1
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-test-deps: installed ${missing[*]}"
