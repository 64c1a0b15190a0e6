"""Contact detection: broad phase (cell grid), narrow phase (node-to-segment,
disks, walls), nodal contact sets and their grouping by particle pair.

Conventions (docs/architecture.md): the normal points from B to A, the gap
is ``(x_A - x_B) . n`` (negative = penetration), ``t = (-n_y, n_x)``; wall
``w`` is body ``-1 - w`` and always B.
"""

from deckrun.contact.broad_phase import (CandidatePairs, bounding_boxes, broad_phase,
                                         broad_phase_reference)
from deckrun.contact.contact_set import ContactSet, wall_code
from deckrun.contact.detection import detect_contacts
from deckrun.contact.narrow_phase import narrow_phase, narrow_phase_reference
from deckrun.contact.pair_table import PairTable, pair_forces, pair_table
from deckrun.contact.snapshot import DISK, POLYLINE, GeometrySnapshot, box_walls

__all__ = [
    "CandidatePairs", "ContactSet", "DISK", "GeometrySnapshot", "POLYLINE", "PairTable",
    "bounding_boxes", "box_walls", "broad_phase", "broad_phase_reference", "detect_contacts",
    "narrow_phase", "narrow_phase_reference", "pair_forces", "pair_table", "wall_code",
]
