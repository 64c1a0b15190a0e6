"""Parent-element data of the triangle formulations: shape functions,
quadrature rules and the (universal) second derivative of the element area.

Parent triangle: corners (0,0), (1,0), (0,1); area 1/2.  Node order as in
``ReferenceMesh``: T3 corners ccw; T6 corners then mid-sides 01, 12, 20.

Formulations (declared in ``deckrun.fem.formulations``; the physics):

* ``T3``     linear triangle, one-point rule, volumetric term per element.
* ``T3-ANP`` linear triangle, volumetric term ``U`` evaluated with the nodal
  average J_a = v_a / V_a (v_a, V_a: one third of the current / reference
  areas of the elements around node a; Bonet & Burton 1998).
* ``T3-ES``  linear triangle whose shear part ``W_mu`` is evaluated on the
  edge-based smoothing cells (ES-FEM, ``deckrun.fem.smoothing``): one
  constant F per mesh edge, the area-weighted mean of the F of the two
  triangles beside it over a third of each; ``U`` with the nodal J of
  T3-ANP (a selective ES/NS-FEM).
* ``T6``     quadratic isoparametric triangle, mean dilatation (P2/P0):
  ``U`` uses the element-mean J = v_e / V_e, shear part by a 3-point rule.
* ``T6-ANP`` the quadratic triangle with a continuous, piecewise-linear
  volumetric field (the pressure space of Taylor-Hood P2/P1): ``U`` at each
  vertex node a with J_a = v_a / V_a, v_a = sum_e int_e L_a J dA and
  V_a = sum_e int_e L_a dA (L_a the linear hat function of vertex a: a
  lumped L2 projection of J onto P1; mid-side nodes carry no group). The
  virtual work of the pressure is then int p_h div(du) with p_h linear in
  each element, so a linear pressure gradient is carried exactly (P2/P0
  cannot: docs/validation.md, self-weight). The mere one-third split of
  T3-ANP would test the pressure by its element mean, i.e. P2/P0 again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .formulations import (FORMULATIONS, LUMPING_HRZ, LUMPING_ROW_SUM,  # noqa: F401 (re-exported)
                           SHEAR_AT_POINTS, SHEAR_ON_EDGES, VOLUME_PER_ELEMENT, VOLUME_PER_NODE, VOLUME_PER_VERTEX_WEIGHTED,
                           Formulation, formulation)


def shape_functions(element_type: str, xi: np.ndarray):
    """Shape functions and their parent derivatives.

    Parameters
    ----------
    element_type : "T3" or "T6"
    xi : (q, 2) parent coordinates.

    Returns
    -------
    N : (q, k) values;  dN : (q, k, 2) derivatives d N / d xi.
    """
    xi = np.atleast_2d(np.asarray(xi, dtype=float))
    s, t = xi[:, 0], xi[:, 1]
    L0, L1, L2 = 1.0 - s - t, s, t
    q = xi.shape[0]
    if element_type == "T3":
        N = np.stack([L0, L1, L2], axis=1)
        dN = np.empty((q, 3, 2))
        dN[:, 0] = (-1.0, -1.0)
        dN[:, 1] = (1.0, 0.0)
        dN[:, 2] = (0.0, 1.0)
        return N, dN
    if element_type == "T6":
        N = np.stack([L0 * (2 * L0 - 1), L1 * (2 * L1 - 1), L2 * (2 * L2 - 1),
                      4 * L0 * L1, 4 * L1 * L2, 4 * L2 * L0], axis=1)
        # dL/dxi: L0 -> (-1,-1), L1 -> (1,0), L2 -> (0,1)
        dL = np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
        L = np.stack([L0, L1, L2], axis=1)
        dN = np.empty((q, 6, 2))
        for c in range(3):
            dN[:, c] = (4 * L[:, c] - 1)[:, None] * dL[c]
        for mid, (a, b) in zip((3, 4, 5), ((0, 1), (1, 2), (2, 0))):
            dN[:, mid] = 4 * (L[:, a][:, None] * dL[b] + L[:, b][:, None] * dL[a])
        return N, dN
    raise ValueError(f"unknown element type {element_type!r} (expected T3 or T6)")


def quadrature(rule: str):
    """Triangle quadrature on the parent element (weights sum to 1/2).

    ``"centroid"`` (degree 1), ``"3"`` interior 3-point (degree 2),
    ``"6"`` Dunavant 6-point (degree 4), ``"7"`` Dunavant 7-point (degree 5).
    Returns points (q, 2) and weights (q,).
    """
    if rule == "centroid":
        return np.array([[1 / 3, 1 / 3]]), np.array([0.5])
    if rule == "3":
        p = np.array([[1 / 6, 1 / 6], [2 / 3, 1 / 6], [1 / 6, 2 / 3]])
        return p, np.full(3, 1 / 6)
    if rule == "6":
        a, wa = 0.445948490915965, 0.223381589678011
        b, wb = 0.091576213509771, 0.109951743655322
        p = np.array([[a, a], [1 - 2 * a, a], [a, 1 - 2 * a],
                      [b, b], [1 - 2 * b, b], [b, 1 - 2 * b]])
        return p, 0.5 * np.array([wa] * 3 + [wb] * 3)
    if rule == "7":
        a1, w1 = 0.470142064105115, 0.132394152788506
        b1, w2 = 0.101286507323456, 0.125939180544827
        p = np.array([[1 / 3, 1 / 3],
                      [a1, a1], [1 - 2 * a1, a1], [a1, 1 - 2 * a1],
                      [b1, b1], [1 - 2 * b1, b1], [b1, 1 - 2 * b1]])
        return p, 0.5 * np.array([0.225] + [w1] * 3 + [w2] * 3)
    raise ValueError(f"unknown quadrature rule {rule!r}")


def area_hessian(dN: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Second derivative of the current element area with respect to the
    nodal positions, d^2 v / dx_Ii dx_Kk = sum_q w_q e_ik e_ab dN_Ia dN_Kb.

    It does not depend on the positions (v is a sum of 2x2 determinants,
    bilinear in x), so one (2k, 2k) matrix serves every element.
    dN : (q, k, 2) parent derivatives; w : (q,) weights.
    """
    eps = np.array([[0.0, 1.0], [-1.0, 0.0]])
    H = np.einsum("q,ik,qIa,qKb,ab->IiKk", w, eps, dN, dN, eps)
    k = dN.shape[1]
    return np.ascontiguousarray(H.reshape(2 * k, 2 * k))


@dataclass(frozen=True)
class FormulationData:
    """Everything a kernel needs about one formulation (arrays read-only):
    its declaration's fields and the parent-element arrays built from them."""

    name: str
    element_type: str          # the mesh element type, "T3" or "T6"
    nodes_per_element: int
    dN: np.ndarray             # (q, k, 2) parent derivatives at the stiffness points
    w: np.ndarray              # (q,) stiffness quadrature weights
    volume_mode: int           # VOLUME_PER_ELEMENT, VOLUME_PER_NODE or VOLUME_PER_VERTEX_WEIGHTED
    area_hessian: np.ndarray   # (2k, 2k)
    mass_rule: str             # quadrature used for the consistent mass
    #: VOLUME_PER_NODE: the first ``volume_corners`` nodes of an element (its
    #: vertices) share its area, one ``volume_corners``-th each
    volume_corners: int = 3
    #: VOLUME_PER_VERTEX_WEIGHTED: (q, 3) hat functions of the vertices at
    #: the quadrature points, and (3, 2k, 2k) the Hessians of the weighted
    #: areas int L_a J dA (constant, like area_hessian)
    vertex_weights: np.ndarray = None
    vertex_area_hessians: np.ndarray = None
    #: LUMPING_ROW_SUM or LUMPING_HRZ (``lumped_mass``)
    mass_lumping: str = LUMPING_ROW_SUM
    #: SHEAR_AT_POINTS or SHEAR_ON_EDGES (the quadrature points then carry
    #: the volumetric term only)
    shear_mode: int = SHEAR_AT_POINTS


_CACHE: dict = {}


def formulation_data(name: str) -> FormulationData:
    """Parent data of formulation ``name`` (one of ``FORMULATIONS``),
    built from its declaration (``deckrun.fem.formulations``); ValueError
    for an unknown name."""
    if name in _CACHE:
        return _CACHE[name]
    decl: Formulation = formulation(name)
    pts, w = quadrature(decl.stiffness_rule)
    _, dN = shape_functions(decl.mesh_element_type, pts)
    vertex_weights = vertex_area_hessians = None
    if decl.volume_mode == VOLUME_PER_VERTEX_WEIGHTED:
        L, _ = shape_functions("T3", pts)            # vertex hat functions (q, 3)
        Hw = np.stack([sum(L[q, a] * area_hessian(dN[q:q + 1], w[q:q + 1])
                           for q in range(len(w))) for a in range(3)])
        vertex_weights = np.ascontiguousarray(L)
        vertex_area_hessians = np.ascontiguousarray(Hw)
    data = FormulationData(decl.name, decl.mesh_element_type, decl.nodes_per_element, dN, w,
                           decl.volume_mode, area_hessian(dN, w), decl.mass_rule,
                           volume_corners=decl.volume_corners, vertex_weights=vertex_weights,
                           vertex_area_hessians=vertex_area_hessians,
                           mass_lumping=decl.mass_lumping, shear_mode=decl.shear_mode)
    _CACHE[name] = data
    return data
