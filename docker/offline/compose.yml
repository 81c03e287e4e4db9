# Override of docker-compose.yml for the offline CI run on podman (make test-containers):
#   docker-compose -f docker-compose.yml -f docker/offline/compose.yml ...
# Docker users do not need it. It changes only what the CI machines cannot do as is:
# - zenoh-router: no image can be pulled there, so not eclipse/zenoh but a Python session in
#   router mode (`python -m hfa_bus router`) in the project's own image, listening like
#   docker/zenoh-router.json5 (all interfaces of its container; the host sees it on the
#   loopback port the base file publishes). Its probe is a TCP connect: the REST plugin of
#   the base file's wget probe belongs to zenohd.
# - ulimits: containers there may not raise their rlimits (no CAP_SYS_RESOURCE), and
#   containers created through the API do not get containers.conf's default_ulimits, so
#   each service sets limits the host allows ("error setting rlimit type 7" otherwise).
# Networking is the base file's own: compose's project network (podman's CNI bridge, names
# resolved by the dnsname plugin) and the published loopback ports.

x-offline: &offline
  ulimits:
    nofile: {soft: 1024, hard: 4096}
    nproc: {soft: 4096, hard: 8192}

services:
  zenoh-router:
    <<: *offline
    image: hfa-sitl:latest
    command: ["python", "-m", "hfa_bus", "router", "--listen", "tcp/0.0.0.0:7447"]
    healthcheck:
      test: ["CMD", "python", "docker/healthcheck.py", "tcp", "127.0.0.1:7447"]

  plant:
    <<: *offline

  autopilot:
    <<: *offline

  gcs-check:
    <<: *offline
