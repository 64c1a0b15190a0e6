"""The run driver: the scene (``scene``), the loading protocol, engine
observation, output scheduling (``outputs``, the dump styles of ``dumps``),
the terminal's status lines, the state as arrays (``state``)."""
