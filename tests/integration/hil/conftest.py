"""Reuse the bus integration helpers: bounded child processes, killed by PID."""

from tests.integration.bus.conftest import spawn  # noqa: F401
