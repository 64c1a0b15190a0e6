"""Contact detection in one call: broad phase, then narrow phase."""

from __future__ import annotations

from deckrun.contact.broad_phase import broad_phase, broad_phase_reference
from deckrun.contact.contact_set import ContactSet
from deckrun.contact.narrow_phase import (DEFAULT_MAX_PENETRATION_FRACTION, narrow_phase,
                                          narrow_phase_reference)
from deckrun.contact.snapshot import GeometrySnapshot


def detect_contacts(snapshot: GeometrySnapshot,
                    max_penetration_fraction: float = DEFAULT_MAX_PENETRATION_FRACTION,
                    reference: bool = False) -> ContactSet:
    """All nodal contacts of a configuration (gap < ``snapshot.alert``).

    ``reference=True`` runs the brute-force numpy broad phase and the numpy
    narrow phase instead of the numba kernels (tests, debugging). Overlaps
    deeper than ``max_penetration_fraction`` times the smaller radius are in
    the result's ``overlap_*`` arrays; call ``raise_if_overlapping()`` to
    stop on them.
    """
    if reference:
        return narrow_phase_reference(snapshot, broad_phase_reference(snapshot),
                                      max_penetration_fraction)
    return narrow_phase(snapshot, broad_phase(snapshot), max_penetration_fraction)
