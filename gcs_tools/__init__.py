"""gcs_tools: a ground-station command line that speaks MAVLink only.

``hfa-gcs <command> ...`` (or ``python -m gcs_tools <command> ...``) with the commands
``setpoint``, ``learn``, ``watch``, ``params``, ``mode``, ``log`` and ``plot``. The package imports
nothing from the autopilot, the plant or the bus: only pymavlink, numpy, matplotlib and the
standard library, so it works against any MAVLink autopilot. HFA-specific extras (the learned
gain parameters, NAMED_VALUE_FLOAT names) are shown when the vehicle sends them.

Every command that talks to a vehicle takes ``--signing-key FILE`` (MAVLink 2 signing, the
autopilot's key file format: :mod:`gcs_tools.signing`), also before the command name.

Layout: :mod:`gcs_tools.link` is the only module that touches ``pymavlink.mavutil`` (sockets);
:mod:`gcs_tools.protocol` holds the names and numbers; each command is one module with a thin
``main(argv) -> int`` and pure formatting/parsing functions.
"""

COMMANDS = ("setpoint", "learn", "watch", "params", "mode", "log", "plot")
