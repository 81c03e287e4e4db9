"""Hardware-in-the-loop tools on the plant's keys.

- :mod:`hfa_bus.hil.recording`: the recording file format (pure).
- :mod:`hfa_bus.hil.recorder`: record a live plant or device (``Recorder``, ``record``).
- :mod:`hfa_bus.hil.replay`: the replay stub (``ReplayStub``): recorded Sensors out,
  received ActuatorCommands recorded.
- :mod:`hfa_bus.hil.device_template`: a documented skeleton of a real-device bridge
  (``Device``, ``DeviceBridge``, ``BridgeCore``) with a stand-in ``LagDevice``.

Command line: ``python -m hfa_bus.hil record | replay | device`` (see ``--help``).
"""

from hfa_bus.hil.recording import Record, RecordingError, load_recording, read_recording

__all__ = ["Record", "RecordingError", "load_recording", "read_recording"]
