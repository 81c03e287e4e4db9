#!/usr/bin/env bash
# Everything `make test-containers` needs before the stack runs (idempotent, as root):
#   1. podman, runc, debootstrap, docker-compose (scripts/install-test-deps.sh);
#   2. a check that podman can run a container at all (it fails here, saying why);
#   3. the base image localhost/hfa-base:bookworm, built once (base-image.sh);
#   4. ./wheelhouse: wheels of the dependencies, at the versions of the tested .venv;
#   5. the project image hfa-sitl:latest from the Dockerfile, offline (--network none).
# Podman reads the project's settings (docker/offline/containers.conf), never the system's.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
BASE_IMAGE=localhost/hfa-base:bookworm
IMAGE=localhost/hfa-sitl:latest
export CONTAINERS_CONF="$PWD/docker/offline/containers.conf"

say() { echo "prepare: $*"; }
die() { echo "prepare: error: $*" >&2; exit 1; }
step() { say "$1 ($(( SECONDS - t0 )) s)"; t0=$SECONDS; }
t0=$SECONDS

[ -x "$PY" ] || die "$PY missing: run 'make venv' first"
bash scripts/install-test-deps.sh
step "system packages ready"

# podman info needs no runtime; a container run proves runc, cgroups and rlimits work.
if ! out=$(podman info --format '{{.Host.OCIRuntime.Name}} {{.Host.CgroupManager}}' 2>&1); then
    die "podman cannot start: $out"
fi
say "podman $(podman version --format '{{.Client.Version}}'): runtime/cgroups $out"

bash scripts/containers/base-image.sh
step "base image ready"
if ! out=$(podman run --rm --network none "$BASE_IMAGE" python3 -c 'print("ok")' 2>&1) \
        || [ "$(tail -n1 <<<"$out")" != "ok" ]; then
    die "podman cannot run a container from $BASE_IMAGE: $out"
fi

# Wheels for the offline build: the runtime dependencies and the build backend, named in
# pyproject.toml, pinned to what the venv has (the image runs what the tests ran).
# pip's own cache makes this a few seconds after the first run.
mkdir -p wheelhouse
rm -f wheelhouse/*.whl
reqs=$(mktemp) constraints=$(mktemp)
trap 'rm -f "$reqs" "$constraints"' EXIT
"$PY" - "$reqs" <<'PYEOF'
import sys, tomllib
with open("pyproject.toml", "rb") as f:
    meta = tomllib.load(f)
with open(sys.argv[1], "w") as out:
    out.write("\n".join(meta["project"]["dependencies"] + meta["build-system"]["requires"]))
PYEOF
"$PY" -m pip freeze --exclude-editable >"$constraints"
"$PY" -m pip wheel --quiet --disable-pip-version-check --wheel-dir wheelhouse \
    --requirement "$reqs" --constraint "$constraints"
step "wheelhouse: $(ls wheelhouse/*.whl | wc -l) wheels"

old_id=$(podman image inspect --format '{{ .Id }}' "$IMAGE" 2>/dev/null || true)
# --network none: the build must not need the network (pip installs from the wheelhouse).
build_log=$(mktemp)
trap 'rm -f "$reqs" "$constraints" "$build_log"' EXIT
if ! podman build --network none --tag "$IMAGE" \
        --build-arg BASE_IMAGE="$BASE_IMAGE" \
        --build-arg PIP_NO_INDEX=1 --build-arg PIP_FIND_LINKS=/wheelhouse . >"$build_log" 2>&1; then
    tail -n 60 "$build_log" >&2
    die "podman build of $IMAGE failed (last lines above)"
fi
new_id=$(podman image inspect --format '{{ .Id }}' "$IMAGE")
# A rebuilt image leaves the previous one untagged; remove it unless something uses it.
if [ -n "$old_id" ] && [ "$old_id" != "$new_id" ]; then
    podman rmi "$old_id" >/dev/null 2>&1 || true
fi
step "image $IMAGE ${new_id:0:12}"
