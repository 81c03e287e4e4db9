"""The bus contract shared by the plant, the autopilot and hardware-in-the-loop stubs."""
