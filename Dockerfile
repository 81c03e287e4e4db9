# The project image: plant, autopilot, ground tools and HIL stubs (docker-compose.yml).
#   docker build -t hfa-sitl:latest .
#   docker run --rm -p 127.0.0.1:5760:5760 -e HFA_MAVLINK_BIND=0.0.0.0 hfa-sitl:latest
# The default command is the whole emulator in one container (`python -m autopilot sitl`);
# docker-compose.yml runs the plant and the autopilot as separate services instead.
#
# Build arguments (both optional; users need neither):
#   BASE_IMAGE      any Debian-like image with Python 3.11 and its venv module
#                   (default python:3.11-slim-bookworm; CI, which cannot pull images, uses
#                   localhost/hfa-base:bookworm from scripts/containers/base-image.sh)
#   PIP_NO_INDEX=1 and PIP_FIND_LINKS=/wheelhouse
#                   install offline from ./wheelhouse (wheels built on the host by
#                   scripts/containers/prepare.sh); unset, pip uses the package index.
# pip reads PIP_* from its environment, and a declared ARG is in the environment of RUN.
ARG BASE_IMAGE=python:3.11-slim-bookworm

# Stage 1: a venv with the dependencies and the project, built where pip may run.
FROM ${BASE_IMAGE} AS build
ARG PIP_NO_INDEX
ARG PIP_FIND_LINKS
ENV PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PATH=/opt/venv/bin:$PATH
# A venv, not the system interpreter: Debian's python3 is "externally managed" (PEP 668)
# and refuses pip installs; python:3.11-slim takes a venv just as well.
RUN python3 -m venv /opt/venv
# Empty (a README) unless the host filled it for an offline build.
COPY wheelhouse /wheelhouse
WORKDIR /src
# Dependencies first, so code edits do not reinstall numpy/scipy/numba/zenoh.
COPY pyproject.toml README.md ./
RUN mkdir -p hfa_bus plant_sim autopilot gcs_tools \
    && touch hfa_bus/__init__.py plant_sim/__init__.py autopilot/__init__.py gcs_tools/__init__.py \
    && pip install . \
    && pip uninstall -y hfa-sitl \
    && rm -rf hfa_bus plant_sim autopilot gcs_tools build *.egg-info
COPY hfa_bus ./hfa_bus
COPY plant_sim ./plant_sim
COPY autopilot ./autopilot
COPY gcs_tools ./gcs_tools
RUN pip install --no-deps .

# Stage 2: the venv and the code, without the wheelhouse and the build tree.
FROM ${BASE_IMAGE}
ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PATH=/opt/venv/bin:$PATH \
    # numba caches compiled plant code here (writable by the hfa user)
    NUMBA_CACHE_DIR=/tmp/numba-cache
COPY --from=build /opt/venv /opt/venv

WORKDIR /app
COPY hfa_bus ./hfa_bus
COPY plant_sim ./plant_sim
COPY autopilot ./autopilot
COPY gcs_tools ./gcs_tools
COPY docker ./docker
RUN useradd --create-home --uid 1000 hfa \
    && mkdir -p /home/hfa/state && chown hfa /home/hfa/state

USER hfa
ENV HFA_STATE_DIR=/home/hfa/state
# MAVLink: UDP 18570 -> 14550 (GCS), 14580 -> 14540 (API), TCP 5760 (any number of clients)
EXPOSE 5760/tcp 18570/udp 14580/udp
CMD ["python", "-m", "autopilot", "sitl"]
