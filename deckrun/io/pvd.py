"""ParaView time series (.pvd): a list of (physical time, file) pairs.

``PvdSeries`` keeps the list in memory and rewrites the whole .pvd
atomically (temporary file in the same folder + ``os.replace``) at each
``add``, so a killed run always leaves a readable series that lists only
files written completely (write the .vtu first, then ``add`` it).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from .atomic import atomic_open


@dataclass(frozen=True)
class PvdEntry:
    """One data set of the series: physical time (s), part index, and the
    file name relative to the .pvd's folder (POSIX separators)."""

    time: float
    file: str
    part: int = 0


class PvdSeries:
    """A .pvd collection file kept in step with the dumps of a run.

    Parameters
    ----------
    path : the ``.pvd`` file
    resume : if the file exists, start from its entries (a continued run);
        otherwise start empty and overwrite it at the first ``add``

    Times must not decrease; a restarted run calls ``truncate(t)`` first to
    drop entries written after its restart time t.
    """

    def __init__(self, path, resume: bool = True):
        self.path = Path(path)
        self._entries: list[PvdEntry] = []
        if resume and self.path.exists():
            self._entries = read_pvd(self.path)

    @property
    def entries(self) -> list[PvdEntry]:
        """The entries in time order (a copy)."""
        return list(self._entries)

    @property
    def times(self) -> list[float]:
        """Physical times of the entries (s)."""
        return [e.time for e in self._entries]

    def __len__(self) -> int:
        return len(self._entries)

    def _relative(self, file) -> str:
        file = Path(file)
        if file.is_absolute() or file.parent != Path("."):
            # a path as seen from the cwd: express it from the .pvd's folder
            file = Path(os.path.relpath(file.resolve() if not file.is_absolute() else file,
                                        self.path.parent.resolve()))
        return file.as_posix()

    def add(self, time: float, file, part: int = 0) -> None:
        """Append ``file`` at physical ``time`` (s) and rewrite the .pvd.

        ``file`` is a bare file name (taken to be next to the .pvd) or a path
        relative to the current folder or absolute. An entry with the same
        time and part as the last one is replaced (a repeated dump).
        """
        time = float(time)
        rel = self._relative(file)
        if self._entries and time < self._entries[-1].time:
            raise ValueError(f"{self.path}: time {time} is before the last entry "
                             f"({self._entries[-1].time}); call truncate() after a restart")
        self._entries = [e for e in self._entries if not (e.time == time and e.part == part)]
        self._entries.append(PvdEntry(time, rel, int(part)))
        self.write()

    def truncate(self, after_time: float) -> None:
        """Drop entries with time > ``after_time`` (s) and rewrite the .pvd."""
        self._entries = [e for e in self._entries if e.time <= after_time]
        self.write()

    def write(self) -> None:
        """Rewrite the .pvd atomically from the entries."""
        lines = ['<?xml version="1.0"?>',
                 '<VTKFile type="Collection" version="1.0" byte_order="LittleEndian" '
                 'header_type="UInt64">',
                 '  <Collection>']
        for e in self._entries:
            # repr keeps every digit of the time: series stay exactly ordered
            lines.append(f'    <DataSet timestep="{e.time!r}" group="" part="{e.part}" '
                         f'file="{_escape(e.file)}"/>')
        lines += ['  </Collection>', '</VTKFile>', '']
        with atomic_open(self.path, "w") as f:
            f.write("\n".join(lines))


def _escape(text: str) -> str:
    return (text.replace("&", "&amp;").replace('"', "&quot;")
            .replace("<", "&lt;").replace(">", "&gt;"))


def read_pvd(path) -> list[PvdEntry]:
    """The entries of a .pvd file, sorted by time (stable). Raises
    ``ValueError`` if the file is not a VTK Collection."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ValueError(f"{path}: not a readable .pvd file ({exc})") from exc
    if root.tag != "VTKFile" or root.get("type") != "Collection":
        raise ValueError(f"{path}: not a VTK Collection file")
    entries = [PvdEntry(float(ds.get("timestep", "0")), ds.get("file", ""),
                        int(ds.get("part", "0") or 0))
               for ds in root.iter("DataSet")]
    return sorted(entries, key=lambda e: e.time)
