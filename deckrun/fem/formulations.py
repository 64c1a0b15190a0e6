"""The element formulations, declared as data.

Each formulation is one frozen :class:`Formulation` that says what the rest
of deckrun asks of it: the mesh it needs, its quadrature rules, how its
volumetric energy is grouped, how its mass is lumped and how its nodes are
spaced along an element edge. Assembly (``deckrun.fem.elements.formulation_data``
and the kernels), the mesher and the time-step estimate read these fields;
nothing tests a formulation's name. Adding a formulation is one more
declaration here (plus its volumetric kernel branch when it brings a new
``volume_mode``).

This module imports nothing heavy (no numba, no numpy), so the mesh code
can read the declarations without loading the assembly.
"""

from __future__ import annotations

from dataclasses import dataclass

# Volumetric grouping of the energy U(v_g / V_g), compared against by name in
# the numba kernels (module-level ints are compile-time constants there).
#: one group per element: U(v_e / V_e) (T3; T6 mean dilatation, P2/P0)
VOLUME_PER_ELEMENT = 0
#: one group per vertex node, a ``volume_corners``-th of each element's area
#: to each of its vertices (T3-ANP, Bonet & Burton 1998)
VOLUME_PER_NODE = 1
#: one group per vertex node, each element's area weighted by the vertex's
#: linear hat function (T6-ANP: a lumped L2 projection of J onto P1)
VOLUME_PER_VERTEX_WEIGHTED = 2

# Where the shear part W_mu(F) is evaluated.
#: at the element's quadrature points (every formulation but T3-ES)
SHEAR_AT_POINTS = 0
#: on the edge-based smoothing cells of a linear-triangle mesh (ES-FEM,
#: ``deckrun.fem.smoothing``): one constant F per edge, the area-weighted
#: mean of its two triangles' F over a third of each
SHEAR_ON_EDGES = 1

#: row-sum lumping of the consistent mass (positive for linear triangles)
LUMPING_ROW_SUM = "row-sum"
#: HRZ lumping: the consistent mass's diagonal scaled to the element mass
#: (row sums give zero corner masses for a quadratic triangle)
LUMPING_HRZ = "HRZ"


@dataclass(frozen=True)
class Formulation:
    """One element formulation, as the data its callers read.

    Attributes
    ----------
    name : the deck's spelling (``mesh formulation NAME``)
    mesh_element_type : the reference mesh it needs, ``"T3"`` (3-node
        triangles) or ``"T6"`` (6-node, mid-side nodes on every edge)
    nodes_per_element : nodes of one element (3 or 6)
    stiffness_rule : quadrature rule of the internal force and tangent
        (a name of ``deckrun.fem.elements.quadrature``)
    mass_rule : quadrature rule of the consistent mass
    volume_mode : volumetric grouping, one of the ``VOLUME_*`` constants
    volume_corners : the element's vertex nodes (its first nodes), those that
        carry the volumetric groups of ``VOLUME_PER_NODE`` /
        ``VOLUME_PER_VERTEX_WEIGHTED``
    mass_lumping : ``LUMPING_ROW_SUM`` or ``LUMPING_HRZ``
    node_spacing_factor : node spacing along an element edge over the edge
        length (1 for corner nodes only; 1/2 with a mid-side node). The
        dynamic time-step estimate is scaled by it: measured, the T3-ANP
        default step fails after ~2200 steps with T6, half of it runs.
    doc : one line for the documentation
    shear_mode : where the shear part is evaluated, ``SHEAR_AT_POINTS`` or
        ``SHEAR_ON_EDGES``
    """

    name: str
    mesh_element_type: str
    nodes_per_element: int
    stiffness_rule: str
    mass_rule: str
    volume_mode: int
    mass_lumping: str
    node_spacing_factor: float
    doc: str
    volume_corners: int = 3
    shear_mode: int = SHEAR_AT_POINTS


T3 = Formulation(
    "T3", "T3", 3, stiffness_rule="centroid", mass_rule="3", volume_mode=VOLUME_PER_ELEMENT,
    mass_lumping=LUMPING_ROW_SUM, node_spacing_factor=1.0,
    doc="linear triangle, one-point rule, volumetric term per element")

T3_ANP = Formulation(
    "T3-ANP", "T3", 3, stiffness_rule="centroid", mass_rule="3", volume_mode=VOLUME_PER_NODE,
    mass_lumping=LUMPING_ROW_SUM, node_spacing_factor=1.0,
    doc="linear triangle, volumetric term with the nodal average J_a = v_a / V_a "
        "(averaged nodal pressure)")

# Selective smoothing (ES-FEM shear, NS-FEM volume): the edge cells soften
# the linear triangle's shear response (its stiffness in bending and at
# corners), the nodal J keeps the near-incompressible volume unlocked.
T3_ES = Formulation(
    "T3-ES", "T3", 3, stiffness_rule="centroid", mass_rule="3", volume_mode=VOLUME_PER_NODE,
    mass_lumping=LUMPING_ROW_SUM, node_spacing_factor=1.0, shear_mode=SHEAR_ON_EDGES,
    doc="linear triangle, shear part on edge-based smoothing cells (ES-FEM), volumetric "
        "term with the nodal average J as T3-ANP")

# 3-point rule for T6: exact for the current area (the determinant of a
# linear map is quadratic) and for the linear shear energy; full rank for P2.
T6 = Formulation(
    "T6", "T6", 6, stiffness_rule="3", mass_rule="6", volume_mode=VOLUME_PER_ELEMENT,
    mass_lumping=LUMPING_HRZ, node_spacing_factor=0.5,
    doc="quadratic isoparametric triangle, mean dilatation (P2/P0)")

T6_ANP = Formulation(
    "T6-ANP", "T6", 6, stiffness_rule="3", mass_rule="6",
    volume_mode=VOLUME_PER_VERTEX_WEIGHTED, mass_lumping=LUMPING_HRZ, node_spacing_factor=0.5,
    doc="quadratic triangle with a continuous piecewise-linear volumetric field (P2/P1)")

#: every formulation by its deck name, in the order the documentation lists them
DECLARATIONS: dict[str, Formulation] = {f.name: f for f in (T3, T3_ANP, T3_ES, T6, T6_ANP)}
#: the deck names
FORMULATIONS = tuple(DECLARATIONS)


def formulation(name: str) -> Formulation:
    """The declaration of formulation ``name`` (one of ``FORMULATIONS``);
    ValueError for another name."""
    try:
        return DECLARATIONS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown element formulation {name!r}; expected one of "
                         f"{', '.join(FORMULATIONS)}") from None


__all__ = ["Formulation", "DECLARATIONS", "FORMULATIONS", "formulation", "VOLUME_PER_ELEMENT",
           "VOLUME_PER_NODE", "VOLUME_PER_VERTEX_WEIGHTED", "SHEAR_AT_POINTS", "SHEAR_ON_EDGES",
           "LUMPING_ROW_SUM", "LUMPING_HRZ", "T3", "T3_ANP", "T3_ES", "T6", "T6_ANP"]
