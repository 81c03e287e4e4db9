# HFA SITL on docker-compose: a zenoh router, the plant, the autopilot, and a test service.
#
#   docker compose up -d                  # router + plant + autopilot (MAVLink on 127.0.0.1:5760)
#   docker compose --profile test up --exit-code-from gcs-check   # + the GCS check, its exit code
#   docker compose down
#
# Configuration by environment (shell or .env): HFA_VEHICLE, HFA_SYNC (realtime|lockstep),
# HFA_PLANT_MODEL (nonlinear|linear), HFA_MEASUREMENT (full|output), HFA_ETA_DEG,
# HFA_SENSOR_HZ, HFA_SPEED, HFA_SENSORS (ideal|typical), HFA_SENSOR_SCALE. Zenoh: every
# service is a client of the router.
# Tested two ways without a Docker engine: `make test-containers` runs this file in real
# containers on podman (with docker/offline/compose.yml: no image can be pulled there), and
# tests/integration/compose runs each service's command and environment below as a local
# process (host names -> 127.0.0.1): keep commands in exec form and configuration in
# `environment`.

x-zenoh-client: &zenoh-client
  HFA_VEHICLE: ${HFA_VEHICLE:-vfa1}
  HFA_ZENOH_MODE: client
  HFA_ZENOH_CONNECT: tcp/zenoh-router:7447

services:
  zenoh-router:
    # Pinned to the eclipse-zenoh version of pyproject.toml (1.10.2).
    image: eclipse/zenoh:1.10.2
    command: ["--config", "/zenoh/config.json5"]
    volumes:
      - ./docker/zenoh-router.json5:/zenoh/config.json5:ro
    ports:
      - "127.0.0.1:7447:7447/tcp"   # for HIL devices and tools on the host
    healthcheck:
      test: ["CMD-SHELL", "wget -q -O /dev/null 'http://127.0.0.1:8000/@/*/router' || exit 1"]
      interval: 5s
      timeout: 3s
      retries: 12
    restart: unless-stopped

  plant:
    build: .
    image: hfa-sitl:latest
    command: ["python", "-m", "plant_sim", "run"]
    environment:
      <<: *zenoh-client
      HFA_SYNC: ${HFA_SYNC:-realtime}
      HFA_PLANT_MODEL: ${HFA_PLANT_MODEL:-nonlinear}
      HFA_MEASUREMENT: ${HFA_MEASUREMENT:-full}
      HFA_ETA_DEG: ${HFA_ETA_DEG:-5}
      HFA_SENSOR_HZ: ${HFA_SENSOR_HZ:-100}
      HFA_SENSORS: ${HFA_SENSORS:-ideal}
      HFA_SENSOR_SCALE: ${HFA_SENSOR_SCALE:-1}
      HFA_SPEED: ${HFA_SPEED:-1}
    depends_on:
      zenoh-router:
        condition: service_healthy
    healthcheck:
      # Liveliness token present and Sensors flowing (lenient: a health probe, not a
      # conformance run; `python -m hfa_bus check` without options is the strict one).
      test: ["CMD", "python", "-m", "hfa_bus", "check", "--seconds", "2", "--min-samples", "2",
             "--rate-tolerance", "0.5", "--max-jitter-ms", "1000", "--max-gap-fraction", "0.5"]
      interval: 15s
      timeout: 10s
      retries: 3
      start_period: 60s   # numba compiles the plant on first start
    restart: unless-stopped

  autopilot:
    image: hfa-sitl:latest
    command: ["python", "-m", "autopilot", "run"]
    environment:
      <<: *zenoh-client
      HFA_MAVLINK_BIND: 0.0.0.0       # reachable from other containers and published below
      HFA_STATE_DIR: /home/hfa/state
    volumes:
      - autopilot-state:/home/hfa/state
    ports:
      - "127.0.0.1:5760:5760/tcp"     # MAVLink TCP server: QGC, MAVProxy, pymavlink, hfa-gcs
    depends_on:
      zenoh-router:
        condition: service_healthy
      plant:
        condition: service_started
    healthcheck:
      # MAVLink TCP server up (the autopilot opens it once it is on the bus)
      test: ["CMD", "python", "docker/healthcheck.py", "tcp", "127.0.0.1:5760"]
      interval: 5s
      timeout: 3s
      retries: 12
      start_period: 20s
    restart: unless-stopped

  gcs-check:
    # The integration-test service: a pymavlink script against the autopilot; exits 0 on pass.
    image: hfa-sitl:latest
    profiles: ["test"]
    command: ["python", "docker/gcs_check.py"]
    environment:
      HFA_GCS_URL: tcp:autopilot:5760
      HFA_GCS_TIMEOUT_S: "90"
      HFA_GCS_SETPOINT: "-2"          # cruise default (off-trim speeds need a learned gain)
    depends_on:
      autopilot:
        condition: service_healthy

volumes:
  autopilot-state:
