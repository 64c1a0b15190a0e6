"""The integrator seam: how the engine advances its scene by one step.

An integrator is an object with

    name : str
    advance(engine, h) -> StepStats

``advance`` takes one step of at most ``h`` seconds (its own step control
may take less), leaves the engine's state at the end of the step, and
raises :class:`~deckrun.errors.NumericalFailure` with the state of the last
good step restored when it cannot. Integrators register by name (like
LAMMPS's ``run_style``): adding one touches its own module and one
``@register`` line; ``EngineSettings.integrator`` picks it.
"""

from __future__ import annotations

from typing import Protocol

from deckrun.solver.records import StepStats

#: name -> integrator class, filled by :func:`register`
INTEGRATORS: dict[str, type] = {}


class Integrator(Protocol):
    name: str

    def advance(self, engine, h: float) -> StepStats:
        """Take one step of at most ``h`` s on ``engine``; return its stats."""


def register(name: str):
    """Class decorator: make an integrator selectable as ``name``."""
    def deco(cls):
        cls.name = name
        INTEGRATORS[name] = cls
        return cls
    return deco


def integrator_names() -> tuple[str, ...]:
    """Names of every registered integrator."""
    _load_builtin()
    return tuple(INTEGRATORS)


def make_integrator(name: str) -> Integrator:
    """A fresh integrator of the registered ``name``."""
    _load_builtin()
    return INTEGRATORS[name]()


def _load_builtin():
    # the built-in integrators register themselves on import
    from deckrun.solver import moreau_jean, quasistatic  # noqa: F401

