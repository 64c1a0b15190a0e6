"""Force and stress distributions: PDF tables and the participation number."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from deckrun.analysis.network import ForceNetwork

#: Column names of a PDF table, in order.
PDF_HEADER = ("bin_left", "bin_right", "bin_centre", "count", "pdf")


@dataclass(frozen=True, eq=False)
class PdfTable:
    """A histogram normalised as a probability density.

    Attributes
    ----------
    edges : ndarray(shape=[nb + 1])  bin edges of the normalised variable
    centres : ndarray(shape=[nb])    arithmetic (linear bins) or geometric (log bins) centres
    count : ndarray(shape=[nb], int) samples per bin
    pdf : ndarray(shape=[nb])        count / (n_samples * width): sum pdf * width = 1
                                     over the samples inside the range
    n_samples : int                  samples given (inside or outside the range)
    """

    edges: np.ndarray
    centres: np.ndarray
    count: np.ndarray
    pdf: np.ndarray
    n_samples: int

    def rows(self):
        """Table rows in the order of ``PDF_HEADER``."""
        return [(float(self.edges[k]), float(self.edges[k + 1]), float(self.centres[k]),
                 int(self.count[k]), float(self.pdf[k])) for k in range(self.count.size)]


def pdf_table(values: np.ndarray, bins: int = 20, scale: str = "linear",
              value_range: tuple[float, float] | None = None) -> PdfTable:
    """Probability density of ``values`` on ``bins`` linear or log-spaced bins.

    Parameters
    ----------
    values : ndarray(shape=[n])  samples (for ``scale="log"`` only positive ones are binned)
    bins : int                   number of bins
    scale : "linear" | "log"     linear: equal widths on [lo, hi] (default [0, max]);
                                 log: equal ratios on [lo, hi] (default [min, max] of
                                 the positive samples)
    value_range : (lo, hi)       bin range; samples outside it are counted in
                                 ``n_samples`` but in no bin; a None end takes
                                 its default
    """
    values = np.asarray(values, dtype=np.float64).ravel()
    if scale not in ("linear", "log"):
        raise ValueError(f"pdf scale must be 'linear' or 'log', got {scale!r}")
    bins = int(bins)
    if bins < 1:
        raise ValueError(f"pdf needs at least one bin, got {bins}")
    n = values.size
    sample = values[values > 0] if scale == "log" else values
    if sample.size == 0:
        lo, hi = (1.0, 10.0) if scale == "log" else (0.0, 1.0)
    elif scale == "log":
        lo, hi = float(sample.min()), float(sample.max())
    else:
        lo, hi = min(0.0, float(sample.min())), float(sample.max())
    given_lo, given_hi = (None, None) if value_range is None else value_range
    if given_lo is None and given_hi is None and hi <= lo:
        hi = lo * 1.0001 + (0 if scale == "log" else 1e-12) if lo != 0 else 1.0
    lo = lo if given_lo is None else float(given_lo)
    hi = hi if given_hi is None else float(given_hi)
    if not hi > lo:
        raise ValueError(f"pdf bin range needs lo < hi, got [{lo:g}, {hi:g}]")
    if scale == "log":
        if lo <= 0:
            raise ValueError("log-spaced bins need a positive lower bound")
        edges = np.geomspace(lo, hi, bins + 1)
        centres = np.sqrt(edges[:-1] * edges[1:])
    else:
        edges = np.linspace(lo, hi, bins + 1)
        centres = 0.5 * (edges[:-1] + edges[1:])
    count, _ = np.histogram(sample, bins=edges)
    width = np.diff(edges)
    pdf = count / (n * width) if n else np.zeros(bins)
    return PdfTable(edges, centres, count.astype(np.int64), pdf, n)


def pair_normal_forces(network: ForceNetwork, include_walls: bool = False) -> np.ndarray:
    """Normal forces f_n of the force-bearing pairs (N/m), ndarray(shape=[n]).

    Particle-particle pairs only unless ``include_walls``; rattlers' pairs
    are kept (a pair with a non-zero force is a contact of the network).
    """
    select = network.bearing.copy()
    if not include_walls:
        select &= ~network.pairs.is_wall
    return network.pairs.f_n[select]


def normal_force_pdf(network: ForceNetwork, bins: int = 20, scale: str = "linear",
                     value_range=None, include_walls: bool = False) -> PdfTable:
    """PDF of f_n / <f_n> over force-bearing pairs (see :func:`pdf_table`)."""
    fn = pair_normal_forces(network, include_walls)
    normalised = fn / fn.mean() if fn.size else fn
    return pdf_table(normalised, bins=bins, scale=scale, value_range=value_range)


def participation_number(forces: np.ndarray) -> float:
    """Gamma = (N_c sum_i q_i^2)^-1 = <f>^2 / <f^2>, q_i = f_i / sum_j f_j.

    Over the given non-zero forces (N_c of them); Gamma lies in [1/N_c, 1]:
    1 when all forces are equal, 1/N_c when one carries everything. The
    paper prints sum q_i (always 1/N_c): a typo (REFERENCE.md §A).
    NaN for an empty set.
    """
    f = np.asarray(forces, dtype=np.float64)
    if f.size == 0:
        return float("nan")
    return float(f.mean() ** 2 / np.mean(f * f))
