"""Contact detection: broad phase (cell grid), narrow phase (node-to-segment,
disks, walls), nodal contact sets and their grouping by particle pair.

Conventions (docs/architecture.md): the normal points from B to A, the gap
is ``(x_A - x_B) . n`` (negative = penetration), ``t = (-n_y, n_x)``; wall
``w`` is body ``-1 - w`` and always B.

The numba kernels load on the first detection, so importing the package
(e.g. for the pair definitions of :mod:`deckrun.contact.pairs`, which the
analysis and the plots use) does not import numba.
"""

from deckrun.contact.broad_phase import (CandidatePairs, bounding_boxes, broad_phase,
                                         broad_phase_reference)
from deckrun.contact.contact_set import ContactSet, wall_code
from deckrun.contact.detection import detect_contacts
from deckrun.contact.narrow_phase import narrow_phase, narrow_phase_reference
from deckrun.contact.pairs import (PairForces, PairTable, group_pairs, orient_contacts, pair_forces,
                                   pair_forces_of)
from deckrun.contact.snapshot import BOX_WALLS, DISK, POLYLINE, GeometrySnapshot, box_walls

__all__ = [
    "BOX_WALLS", "CandidatePairs", "ContactSet", "DISK", "GeometrySnapshot", "POLYLINE", "PairForces",
    "PairTable", "bounding_boxes", "box_walls", "broad_phase", "broad_phase_reference",
    "detect_contacts", "group_pairs", "narrow_phase", "narrow_phase_reference",
    "orient_contacts", "pair_forces", "pair_forces_of", "wall_code",
]
