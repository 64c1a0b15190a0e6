"""The element formulations are data (deckrun.fem.formulations): each
declaration is consistent with the parent element it names, the kernels'
parent data are built from its fields, and the mesher and the time-step
estimate read its fields."""

from __future__ import annotations

import numpy as np
import pytest

from deckrun.fem.elements import formulation_data, quadrature, shape_functions
from deckrun.fem.formulations import (DECLARATIONS, FORMULATIONS, LUMPING_HRZ, LUMPING_ROW_SUM,
                                      VOLUME_PER_ELEMENT, VOLUME_PER_NODE,
                                      VOLUME_PER_VERTEX_WEIGHTED, Formulation, formulation)
from deckrun.mesh import ELEMENT_TYPES, MeshError, normalise_element_type


@pytest.mark.parametrize("name", FORMULATIONS)
def test_a_declaration_is_consistent_with_its_element(name):
    decl = formulation(name)
    assert isinstance(decl, Formulation) and decl.name == name and decl.doc
    assert decl.mesh_element_type in ELEMENT_TYPES
    assert decl.volume_mode in (VOLUME_PER_ELEMENT, VOLUME_PER_NODE, VOLUME_PER_VERTEX_WEIGHTED)
    assert decl.mass_lumping in (LUMPING_ROW_SUM, LUMPING_HRZ)
    pts, w = quadrature(decl.stiffness_rule)
    N, dN = shape_functions(decl.mesh_element_type, pts)
    assert N.shape[1] == decl.nodes_per_element and abs(w.sum() - 0.5) < 1e-15
    # node spacing along an edge: corners only (2 nodes an edge) or a mid-side node (3)
    nodes_per_edge = {3: 2, 6: 3}[decl.nodes_per_element]
    assert decl.node_spacing_factor == 1.0 / (nodes_per_edge - 1)
    fd = formulation_data(name)
    assert (fd.element_type, fd.nodes_per_element, fd.volume_mode, fd.mass_rule,
            fd.mass_lumping) == (decl.mesh_element_type, decl.nodes_per_element,
                                 decl.volume_mode, decl.mass_rule, decl.mass_lumping)
    assert fd.dN.tobytes() == dN.tobytes() and fd.w.tobytes() == w.tobytes()
    assert (fd.vertex_weights is not None) == (decl.volume_mode == VOLUME_PER_VERTEX_WEIGHTED)
    assert normalise_element_type(name) == decl.mesh_element_type


def test_the_mesh_types_and_unknown_names():
    assert [normalise_element_type(t) for t in ELEMENT_TYPES] == list(ELEMENT_TYPES)
    assert FORMULATIONS == tuple(DECLARATIONS) == ("T3", "T3-ANP", "T3-ES", "T6", "T6-ANP")
    with pytest.raises(ValueError, match="expected one of T3, T3-ANP, T3-ES, T6, T6-ANP"):
        formulation("Q4")
    with pytest.raises(MeshError, match="unknown element type 'Q4'"):
        normalise_element_type("Q4")


def test_the_lumped_mass_follows_the_declared_lumping():
    from deckrun.fem import lumped_mass
    from deckrun.testing.meshes import unit_square

    for name in FORMULATIONS:
        mesh = unit_square(2, element_type=formulation(name).mesh_element_type)
        m = lumped_mass(name, mesh.nodes, mesh.elements, 1000.0)
        assert m.sum() == pytest.approx(1000.0, rel=1e-13) and np.all(m > 0)
