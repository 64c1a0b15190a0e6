"""The registered integrator styles: lookup by name or deck keyword,
``solver integrator auto`` resolved for a scene, the styles' settings
fields (the ``solver`` keywords they add).

The built-in styles, every module of :mod:`deckrun.solver.integrators`,
are imported on the first lookup; a style defined elsewhere (a test, a
user's module) registers when its module is imported
(:func:`deckrun.solver.integrator.register`).
"""

from __future__ import annotations

import importlib
import pkgutil
from dataclasses import fields, replace

from deckrun.solver.integrator import INTEGRATORS, IntegratorStyle

_BUILTIN_LOADED = [False]


def _load_builtin():
    """Import every module of :mod:`deckrun.solver.integrators` (each
    registers its styles)."""
    if _BUILTIN_LOADED[0]:
        return
    _BUILTIN_LOADED[0] = True
    from deckrun.solver import integrators

    for info in pkgutil.iter_modules(integrators.__path__):
        importlib.import_module(f"{integrators.__name__}.{info.name}")


def _styles() -> list[tuple[str, type]]:
    """(name, class) of every style, by name (one order, whichever module
    happened to be imported first)."""
    _load_builtin()
    return sorted(INTEGRATORS.items())


def integrator_names() -> tuple[str, ...]:
    """Registry names of every integrator style, sorted."""
    return tuple(name for name, _ in _styles())


def integrator_class(name: str) -> type:
    """The style registered as ``name`` (ValueError naming the choices)."""
    _load_builtin()
    try:
        return INTEGRATORS[name]
    except KeyError:
        raise ValueError(f"integrator must be one of {', '.join(INTEGRATORS)}, "
                         f"got {name!r}") from None


def integrator_keywords() -> dict[str, str]:
    """``solver integrator`` word -> registry name, ``auto`` first."""
    _load_builtin()
    return {"auto": "auto", **{cls.keyword: name for name, cls in _styles()}}


def make_integrator(name: str, settings=None) -> IntegratorStyle:
    """A fresh integrator of the registered ``name``."""
    return integrator_class(name)(settings)


def resolve(keyword: str, scene) -> str:
    """The registry name ``solver integrator KEYWORD`` means for ``scene``:
    ``auto`` is the first style (by auto_priority) whose ``suits`` holds
    for the scene and the settings its ``solver`` line gives, else the
    default style."""
    table = integrator_keywords()
    if keyword != "auto":
        return table[keyword]
    styles = sorted((cls for _, cls in _styles()), key=lambda c: c.auto_priority)
    for cls in styles:
        if cls.suits(scene, settings_for(cls.name, scene.settings.solver_given)):
            return cls.name
    return next(cls.name for cls in styles if cls.default_style)


def settings_fields() -> list[tuple[type, object]]:
    """(style class, dataclass field) of every style's settings, in
    registration order; a field name two styles (or a style and
    :class:`~deckrun.settings.SolverSettings`) share is a ValueError: each
    is one ``solver`` keyword."""
    from deckrun.settings import SolverSettings

    _load_builtin()
    seen = {f.name: "solver" for f in fields(SolverSettings)}
    out = []
    for name, cls in _styles():
        if not hasattr(cls.Settings, "__dataclass_fields__"):
            continue
        for f in fields(cls.Settings):
            if f.name in seen:
                raise ValueError(f"integrator {name!r}: setting {f.name!r} is declared by "
                                 f"{seen[f.name]!r} already")
            seen[f.name] = name
            out.append((cls, f))
    return out


def settings_for(name: str, given: dict):
    """The ``Settings`` of style ``name`` with the keywords of ``given``
    (a ``solver`` line's keywords; others are ignored) over its defaults."""
    cls = integrator_class(name)
    if not hasattr(cls.Settings, "__dataclass_fields__"):
        return cls.Settings()
    own = {f.name for f in fields(cls.Settings)}
    return replace(cls.Settings(), **{k: v for k, v in given.items() if k in own})
