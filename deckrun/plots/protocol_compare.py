"""The same cases prepared two ways: jammed with the run's friction, or without.

The paper does not say whether its rigid preparation jammed with friction.
The study deck jams with the run's friction unless ``-var jam_mu 0`` jams it
frictionless and switches the friction on for the compression.
:func:`protocol_tables_markdown` sets a study of the second kind beside the
seed study of the first (same shape, mu, seed and N): per case, and as the
mean ± standard deviation over the seeds with Welch's t of the difference,
the quantities the paper's jamming and coordination claims rest on
(:data:`QUANTITIES`).
"""

from __future__ import annotations

import math
from collections import defaultdict

from deckrun.plots.markdown_tables import table as _table
from deckrun.plots.seed_spread import Spread, plus_minus, step_cell, welch

#: (column title, CaseValues -> value, decimals)
QUANTITIES = (
    ("phi_0", lambda v: v.phi_jam, 4),
    ("Z_0", lambda v: v.z_jam, 2),
    ("Z_0 (2 N_c / N_p)", lambda v: v.z_nc_jam, 2),
    ("xi_end", lambda v: v.xi_end, 2),
    ("phi at P/E 0.3", lambda v: v.end["phi"], 4),
    ("Z at P/E 0.3", lambda v: v.end["Z"], 2),
    ("Gamma at phi 0.95", lambda v: v.at_phi[0.95]["gamma"], 3),
    ("P / P_sd at P/E 1e-3", lambda v: v.p_over_psd[1e-3], 2),
    ("theta asymptote", lambda v: v.theta_inf, 2),
)


def preparation(v) -> str:
    """'jammed at mu X' (the case's friction while jamming)."""
    jam = v.jam_mu if math.isfinite(v.jam_mu) else v.mu
    return f"jammed at mu {jam:g}"


def protocol_tables_markdown(protocol_values, seed_values) -> str:
    """The tables of the module docstring as Markdown; "" when no case of
    ``protocol_values`` (CaseValues jammed otherwise) matches one of
    ``seed_values`` in shape, mu, seed, N and element."""
    def key(v):
        return v.shape, v.mu, v.seed, v.n_particles, v.formulation
    reference = {key(v): v for v in seed_values}
    pairs = [(reference[key(v)], v) for v in protocol_values
             if key(v) in reference and preparation(v) != preparation(reference[key(v)])]
    if not pairs:
        return ""
    groups = defaultdict(list)
    for ref, other in pairs:
        groups[(ref.shape, ref.mu)].append((ref, other))
    titles = [title for title, _, _ in QUANTITIES]
    n = pairs[0][0].n_particles
    out = [f"#### The preparation: jammed with the run's friction or without (N = {n})", "",
           "Mean ± standard deviation over the seeds, each preparation.", ""]
    rows = []
    for (shape, mu), members in groups.items():
        for side in (0, 1):
            cases = [pair[side] for pair in members]
            rows.append([f"{shape}, mu {mu:g}", preparation(cases[0]), str(len(cases))]
                        + [plus_minus(Spread.of(get(c) for c in cases), d)
                           for _, get, d in QUANTITIES])
    out += _table(["case", "preparation", "seeds"] + titles, rows)
    out += ["", "Jammed without friction less jammed with it: the difference of the seed "
            "means (Welch's t), and whether it is resolved (95 %, two-sided).", ""]
    rows = []
    for (shape, mu), members in groups.items():
        cells = []
        for _, get, digits in QUANTITIES:
            a = Spread.of(get(ref) for ref, _ in members)
            b = Spread.of(get(other) for _, other in members)
            cells.append(step_cell(b.mean - a.mean, *welch(a, b), digits))
        rows.append([f"{shape}, mu {mu:g}"] + cells)
    out += _table(["case"] + titles, rows)
    return "\n".join(out) + "\n"
