"""The dump-style registry: what ``dump KIND`` can write.

A style is a :class:`DumpStyle` subclass with a ``name`` (the ``dump``
command's KIND), a file ``suffix``, a ``doc`` line (the ``dump`` command's
documentation) and a :meth:`~DumpStyle.write` of one file; ``@register``
makes it known. :class:`deckrun.driver.outputs.RunOutput` writes each dump
through its style and keeps the style's series (``STEM.pvd``); a restored
run reopens the series through the style too (:meth:`DumpStyle.resume_series`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from deckrun.io.pvd import PvdSeries
from deckrun.io.run_layout import step_file_name

#: name -> style instance, in registration order
DUMP_STYLES: dict[str, "DumpStyle"] = {}


class DumpStyle:
    """One kind of dump: a time series ``STEM.pvd`` of files
    ``STEM_NNNNNN<suffix>`` (``deckrun.io.run_layout.step_file_name``),
    one per dumped step.

    Subclasses set ``name``, ``suffix`` and ``doc`` and define :meth:`write`.
    """

    name: str = ""
    suffix: str = ""
    doc: str = ""

    def write(self, path: Path, engine, ref, context: Callable[[], object]) -> None:
        """Write the engine's current state to ``path``. ``ref``: the run's
        ``observe.Reference``; ``context()``: the step's
        ``AnalysisContext`` (built on first call, shared with the other
        outputs of the step)."""
        raise NotImplementedError

    def file_path(self, stem: Path, step: int) -> Path:
        """The file of step ``step`` of the series ``stem``."""
        return stem.parent / step_file_name(stem.name, step, self.suffix)

    def series_path(self, stem: Path) -> Path:
        """The series' collection file, ``STEM.pvd``."""
        return stem.with_suffix(".pvd")

    def new_series(self, stem: Path) -> PvdSeries:
        """A fresh series (an older ``STEM.pvd`` is overwritten at its first entry)."""
        return PvdSeries(self.series_path(stem), resume=False)

    def resume_series(self, stem: Path, time: float) -> PvdSeries | None:
        """The series of ``stem`` reopened to continue a restored run: its
        entries later than ``time`` (s) dropped; None when there is no
        readable ``STEM.pvd`` (the run then starts it again)."""
        path = self.series_path(stem)
        if not path.exists():
            return None
        try:
            series = PvdSeries(path, resume=True)
        except ValueError:
            return None                   # not a series: the run rewrites it
        series.truncate(time)
        return series


def register(cls: type[DumpStyle]) -> type[DumpStyle]:
    """Class decorator: make dump style ``cls.name`` known."""
    if not cls.name or not cls.suffix:
        raise ValueError(f"dump style {cls.__name__} needs a name and a file suffix")
    if cls.name in DUMP_STYLES:
        raise ValueError(f"dump style '{cls.name}' is registered twice")
    DUMP_STYLES[cls.name] = cls()
    return cls


def dump_style(name: str) -> DumpStyle:
    """The registered style ``name`` (KeyError naming the known ones otherwise)."""
    try:
        return DUMP_STYLES[name]
    except KeyError:
        raise KeyError(f"unknown dump style '{name}' (known: {', '.join(DUMP_STYLES)})") from None


def dump_style_names() -> tuple[str, ...]:
    """Every registered style's name, in registration order."""
    return tuple(DUMP_STYLES)
