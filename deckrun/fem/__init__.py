"""Finite elements of a deformable particle: materials (linear, neo-Hookean),
element formulations (T3, T3-ANP, T3-ES, T6 mean dilatation, T6-ANP), batched numba
assembly of internal force / tangent / masses, and a single-body solver."""

from .assembly import (ElementInversion, consistent_mass, element_fields,
                       element_jacobians, internal_force_and_tangent, lumped_mass,
                       strain_energy)
from .elements import FORMULATIONS
from .material import Material

__all__ = ["Material", "FORMULATIONS", "ElementInversion", "internal_force_and_tangent",
           "strain_energy", "element_fields", "element_jacobians", "lumped_mass",
           "consistent_mass"]
