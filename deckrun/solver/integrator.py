"""The integrator seam: integrator styles, their registry and their hooks.

An integrator style is one module under :mod:`deckrun.solver.integrators`
(or any module that is imported before the deck runs, such as a test): a
subclass of :class:`IntegratorStyle` with ``@register(name, keyword)``.
It owns

* its settings: a dataclass ``Settings`` whose fields are declared with
  :func:`deckrun.settings.setting` (default, bounds, doc). Every field is
  a keyword of the deck's ``solver`` command and a row of
  ``docs/commands.md``, generated from the declaration;
* its state (``state()`` / ``load_state()``: plain numbers and arrays,
  stored in restart files through ``Engine.solver_state``);
* its hooks into a run: ``suits`` (whether ``solver integrator auto``
  picks it for a scene), ``before_run``, ``step_size`` (the step the run
  asks for), ``run_info`` (what it adds to ``run.json``);
* ``advance(engine, h) -> StepStats``: one step of at most ``h`` seconds
  through the engine's public stepping protocol
  (:class:`~deckrun.solver.engine.Engine`), raising
  :class:`~deckrun.errors.NumericalFailure` with the last good state
  restored when it cannot.

Nothing outside a style's module tests a style's name. Styles register by
name like a LAMMPS ``run_style``; :mod:`deckrun.solver.integrator_styles`
imports every module of :mod:`deckrun.solver.integrators` on first lookup,
so adding a style touches no other file. This module is what a style
imports; the lookups live there, so no import runs in a circle.
"""

from __future__ import annotations

from deckrun.solver.records import StepStats

#: name -> integrator style class, filled by :func:`register`
INTEGRATORS: dict[str, type] = {}
#: incremented by every registration (commands rebuild their keywords from it)
REGISTRY_VERSION = [0]


class IntegratorStyle:
    """Base of every integrator style (see the module docstring).

    name: registry name (``EngineSettings.integrator``, run.json);
    keyword: the word ``solver integrator`` takes for it; default_style:
    the one ``auto`` falls back to when no style suits the scene;
    auto_priority: styles whose ``suits`` is asked first (lower first).
    """

    name: str = ""
    keyword: str = ""
    default_style: bool = False
    auto_priority: int = 100

    class Settings:
        """A style without settings."""

    def __init__(self, settings=None):
        self.settings = settings if settings is not None else self.Settings()

    # ---------------------------------------------------------- hooks
    @classmethod
    def suits(cls, scene, settings) -> bool:
        """Whether ``solver integrator auto`` runs ``scene`` with this style
        (``settings``: its Settings as the deck gives them)."""
        return False

    def before_run(self, scene) -> None:
        """Called by the Scene before the first step of every ``run``."""

    def step_size(self, scene, h: float) -> float:
        """The step (s) the run asks for before each step; ``h``: the run's
        time step (``timestep``, or the Scene's default)."""
        return h

    def run_info(self, scene) -> dict:
        """Entries this style adds to run.json (``integrator`` is added for
        every style)."""
        return {}

    # ---------------------------------------------------------- state
    def state(self) -> dict:
        """Everything a restart needs to continue this style's stepping bit
        for bit, as plain numbers and arrays."""
        return {}

    def load_state(self, state: dict) -> None:
        """Restore what :meth:`state` returned."""

    @classmethod
    def state_from_flat(cls, solver_state: dict) -> dict:
        """This style's :meth:`state` from an ``Engine.solver_state`` of the
        layout in which the engine held every style's counters itself
        (restart files of that layout); {} when there is nothing of it."""
        return {}

    # ---------------------------------------------------------- stepping
    def advance(self, engine, h: float) -> StepStats:
        """Take one step of at most ``h`` s on ``engine``; return its stats."""
        raise NotImplementedError


def register(name: str, keyword: str | None = None):
    """Class decorator: make an integrator style selectable as ``name``
    (and as ``keyword`` by ``solver integrator``, default ``name``)."""
    def deco(cls):
        cls.name = name
        cls.keyword = keyword or name
        clash = [n for n, c in INTEGRATORS.items() if c.keyword == cls.keyword and n != name]
        if clash:
            raise ValueError(f"integrator keyword {cls.keyword!r} is taken by {clash[0]!r}")
        INTEGRATORS[name] = cls
        REGISTRY_VERSION[0] += 1
        return cls
    return deco
