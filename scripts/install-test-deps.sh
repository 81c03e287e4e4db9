#!/usr/bin/env bash
# System packages the test suite needs beyond the venv (idempotent; run as root in CI).
#
# - docker-compose (Debian's 1.29 package): a real compose implementation, used by
#   tests/integration/compose to validate docker-compose.yml (`docker-compose config`)
#   and to resolve it for the compose-driven process test, and by `make test-containers`
#   to run the stack on podman. It brings /usr/bin/python3 with python3-yaml, which the
#   tests use to read the resolved file.
# - gcc: compiles the C round-trip test of the bus header (tests/integration/bus).
# - podman and runc: the container engine of `make test-containers` (there is no Docker
#   engine; docker-compose drives podman through its Docker-compatible API). runc, not
#   podman's default crun, which fails on these machines' hybrid cgroups. The CNI dnsname
#   plugin lets containers on a compose network find each other by service name
#   (tcp/zenoh-router:7447); without it only IP addresses work.
# - debootstrap: builds the base image offline (scripts/containers/base-image.sh), since
#   nothing can be pulled from an image registry.
set -euo pipefail

missing=()
command -v docker-compose >/dev/null 2>&1 || missing+=(docker-compose)
command -v gcc >/dev/null 2>&1 || missing+=(gcc)
command -v podman >/dev/null 2>&1 || missing+=(podman)
command -v runc >/dev/null 2>&1 || missing+=(runc)
[ -x /usr/lib/cni/dnsname ] || missing+=(golang-github-containernetworking-plugin-dnsname)
command -v debootstrap >/dev/null 2>&1 || missing+=(debootstrap)
if [ ${#missing[@]} -eq 0 ]; then
    echo "install-test-deps: nothing to install (docker-compose, gcc, podman, runc, dnsname, debootstrap present)"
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
