"""Every statistic of the paper, as pure functions of a :class:`Snapshot`.

Modules: ``snapshot`` (the data), ``stress`` (phi, eps, wall and granular
pressures, particle stresses), ``network`` (contact pairs, rattlers, Z,
P_c), ``distributions`` (PDF tables, participation number), ``geometry``
(circularity, rearrangement, local strain), ``compaction`` (bulk modulus of
a series, the compaction model and its fits), ``registry`` (compute styles
and thermo keywords by name). Definitions follow REFERENCE.md §A.
"""

from deckrun.analysis.compaction import (
    CompactionFit, CoordinationFit, XiEstimates, bulk_modulus, bulk_modulus_model,
    fit_coordination, fit_phi_max, pressure_model, pressure_small_deformation, shape_factor,
    xi_end_points, xi_estimates)
from deckrun.analysis.distributions import (
    PDF_HEADER, PdfTable, normal_force_pdf, pair_normal_forces, participation_number,
    pdf_table)
from deckrun.analysis.geometry import (
    LocalStrains, assembly_centre, circularities, circularity, jamming_branch_lengths,
    jamming_pair_listed, local_strain, local_strains, rearrangement,
    regular_polygon_circularity)
from deckrun.analysis.network import (
    ForceNetwork, bearing_particle_pairs, connectivity, contact_pairs, coordination, force_bearing,
    force_network, touching_wall)
from deckrun.analysis.registry import (
    COMPUTE_STYLES, THERMO_KEYWORDS, AnalysisContext, check_compute_options,
    check_thermo_keywords, compute_kind, compute_style, compute_table, thermo_keyword,
    thermo_values)
from deckrun.analysis.snapshot import WALL_NAMES, Snapshot, wall_body, wall_index
from deckrun.analysis.stress import (
    granular_stress, packing_fraction, particle_moments, particle_pressures,
    particle_stresses, relative_deviation, stress_pressure, volumetric_strain,
    wall_pressure, wall_pressures)

__all__ = [name for name in dir() if not name.startswith("_")]
