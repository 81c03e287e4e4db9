"""The harness that the tests, the benchmarks, the studies and the report share.

- ``system``: the plant and the autopilot as real processes on loopback (``Services``,
  ``flying_system``), a zenoh ``Observer`` of them, a MAVLink ``Gcs``, bounded waits;
- ``campaigns``: learning runs asked for over MAVLink against running services, judged
  against plant_sim's linearization (``Judge``);
- ``offline``: the autopilot's core and the plant's core in one loop, without the bus.

Not installed with the project (the container images do not need it): it is imported from
the repository root, as the tests and ``python -m bench`` run.
"""
