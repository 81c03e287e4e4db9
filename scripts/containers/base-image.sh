#!/usr/bin/env bash
# The CI base image, built offline: Debian bookworm with Python 3.11 (debootstrap from the
# Debian mirror apt already uses), imported into podman as localhost/hfa-base:bookworm.
#
# Nothing can be pulled from an image registry on the CI machines, so `FROM
# python:3.11-slim` cannot be used there; the Dockerfile takes this image as BASE_IMAGE.
# The build takes about 2 minutes and 300 MB, so it is done once: podman's own storage
# keeps the image between runs, labelled with a hash of the recipe below, and a present
# image with the same recipe is reused (a changed recipe rebuilds it).
#
# Environment: CONTAINERS_CONF (the project's podman settings, set by prepare.sh),
# HFA_DEBIAN_MIRROR (default: the first bookworm mirror of the apt sources).
set -euo pipefail

IMAGE=localhost/hfa-base:bookworm
SUITE=bookworm
VARIANT=minbase
# python3-venv: the Dockerfile makes a venv (Debian's python3 is "externally managed",
# PEP 668, so pip refuses to install into it); it brings ensurepip's pip wheel.
INCLUDE=python3,python3-venv,ca-certificates
# Image settings an imported tarball lacks; PATH as Debian's own images set it (the
# Dockerfile prepends its venv to $PATH, which must then exist).
CHANGES=("ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin"
         "ENV LANG=C.UTF-8" 'CMD ["/bin/bash"]')
LABEL=org.hfa-sitl.base-recipe
recipe=$(printf '%s\n' "$SUITE" "$VARIANT" "$INCLUDE" "${CHANGES[@]}" | sha256sum | cut -c1-16)

say() { echo "base-image: $*"; }
die() { echo "base-image: error: $*" >&2; exit 1; }

command -v podman >/dev/null || die "podman is not installed (scripts/install-test-deps.sh)"
command -v debootstrap >/dev/null || die "debootstrap is not installed (scripts/install-test-deps.sh)"

# One build at a time on this machine (two checkouts may prepare at once).
mkdir -p /run/lock
exec 9>/run/lock/hfa-sitl-base-image.lock
flock --timeout 900 9 || die "another base image build held the lock for 15 minutes"

old_id=
if podman image exists "$IMAGE"; then
    old_id=$(podman image inspect --format '{{ .Id }}' "$IMAGE")
    have=$(podman image inspect --format "{{ index .Labels \"$LABEL\" }}" "$IMAGE")
    if [ "$have" = "$recipe" ]; then
        say "$IMAGE present (recipe $recipe): not rebuilt"
        exit 0
    fi
    say "$IMAGE has recipe '${have}', want $recipe: rebuilding"
fi

mirror_from_apt() {
    # deb822 (.sources: "URIs:" then "Suites:") and one-line ("deb URI SUITE ...") entries;
    # the first whose suites include $SUITE itself (not bookworm-security/-updates).
    local f
    for f in /etc/apt/sources.list.d/*.sources; do
        [ -f "$f" ] || continue
        awk -v suite="$SUITE" '
            /^[[:space:]]*$/ { if (uri != "" && ok) { print uri; found = 1; exit } uri = ""; ok = 0; next }
            tolower($1) == "uris:" { uri = $2 }
            tolower($1) == "suites:" { for (i = 2; i <= NF; i++) if ($i == suite) ok = 1 }
            END { if (!found && uri != "" && ok) print uri }' "$f"
    done
    for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.list; do
        [ -f "$f" ] || continue
        awk -v suite="$SUITE" '$1 == "deb" {
              i = 2; if ($i ~ /^\[/) { while ($i !~ /\]$/) i++; i++ }
              if ($(i + 1) == suite) { print $i; exit } }' "$f"
    done
}
mirror=${HFA_DEBIAN_MIRROR:-$(mirror_from_apt | head -n1 || true)}
[ -n "$mirror" ] || die "no $SUITE mirror in the apt sources; set HFA_DEBIAN_MIRROR"

root=$(mktemp -d /var/tmp/hfa-base.XXXXXX)
trap 'rm -rf "$root"' EXIT
say "debootstrap $SUITE ($VARIANT, $INCLUDE) from $mirror"
start=$SECONDS
if ! debootstrap --variant="$VARIANT" --include="$INCLUDE" "$SUITE" "$root" "$mirror" \
        >"$root.log" 2>&1; then
    tail -n 30 "$root.log" >&2
    rm -f "$root.log"
    die "debootstrap failed (log above)"
fi
rm -f "$root.log"
# Package caches are of no use in an image that never runs apt.
rm -rf "$root"/var/cache/apt/archives/*.deb "$root"/var/lib/apt/lists/*
say "debootstrap done in $((SECONDS - start)) s; importing"
change_args=(--change "LABEL $LABEL=$recipe")
for c in "${CHANGES[@]}"; do change_args+=(--change "$c"); done
tar -C "$root" -c . | podman import --quiet "${change_args[@]}" - "$IMAGE" >/dev/null
# The replaced image is now untagged; remove it unless something still uses it.
if [ -n "$old_id" ]; then podman rmi "$old_id" >/dev/null 2>&1 || true; fi
say "$IMAGE built in $((SECONDS - start)) s (recipe $recipe)"
