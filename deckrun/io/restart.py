"""Restart files: everything needed to continue a run bit-for-bit.

A restart holds the Simulation's settings and its Scene (engine state:
bodies, meshes, displacements, velocities, walls, contact reactions for the
warm start, RNG state, step and time counters; the particle list, the
jamming reference and the (phi, P) history), plus the deck's hash. It is a
pickle (protocol 5) written atomically, with a format number checked on
reading. Open file handles (thermo.csv, .pvd series) are not stored: the
restarted run opens its own, appending to thermo.csv.

Only read restart files you wrote: a pickle can run code when loaded.
"""

from __future__ import annotations

import pickle
from dataclasses import fields
from pathlib import Path

from deckrun.errors import DeckError
from deckrun.io.atomic import atomic_open

FORMAT = 1
MAGIC = "deckrun-restart"


def write_restart(sim, path) -> Path:
    """Write ``sim`` (a Simulation) to ``path``; returns the path."""
    from deckrun import __version__

    settings = {f.name: getattr(sim, f.name) for f in fields(sim)
                if f.name not in ("_scene", "output_dir")}
    payload = {"magic": MAGIC, "format": FORMAT, "version": __version__,
               "settings": settings, "scene": sim._scene}
    path = Path(path)
    with atomic_open(path, "wb", fsync=True) as handle:
        pickle.dump(payload, handle, protocol=5)
    return path


def read_restart(sim, path) -> None:
    """Restore the state written by :func:`write_restart` into ``sim``."""
    path = Path(path)
    try:
        with open(path, "rb") as handle:
            payload = pickle.load(handle)
    except FileNotFoundError:
        raise DeckError(f"read_restart: file not found: '{path}'") from None
    except (pickle.UnpicklingError, EOFError, AttributeError, ImportError) as err:
        raise DeckError(f"read_restart: '{path}' is not a deckrun restart file ({err})") from None
    if not isinstance(payload, dict) or payload.get("magic") != MAGIC:
        raise DeckError(f"read_restart: '{path}' is not a deckrun restart file")
    if payload.get("format") != FORMAT:
        raise DeckError(f"read_restart: '{path}' has restart format {payload.get('format')}, "
                        f"this deckrun reads format {FORMAT}")
    for name, value in payload["settings"].items():
        setattr(sim, name, value)
    scene = payload["scene"]
    if scene is not None:
        scene.attach(sim)
    sim._scene = scene
