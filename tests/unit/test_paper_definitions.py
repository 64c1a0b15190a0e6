"""The paper's definitions beside ours, each on a small case worked by hand:
xi from the end points and by least squares, phi on current and undeformed
areas, Z_0 with wall contacts counted once, twice (the paper's 2 N_c / N_p)
or not at all, the local strain <ln(l/<d>)> (over every contact and over
those since jamming) beside ours <ln(l/l_0)>, and P_c over the interior
particles beside all of them; then the jammed state's contacts and
coordinations as a run records them (Reference, run.json). Where the
figures, the report and the sweep summary show them:
test_paper_definitions_outputs.py."""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pytest

from deckrun.analysis import (AnalysisContext, compute_table, connectivity, coordination,
                              force_network, local_strains, thermo_values, touching_wall,
                              xi_end_points, xi_estimates)
from deckrun.driver.observe import Reference
from deckrun.testing import snapshots

# ------------------------------------------------------------------ xi

# Z - Z_0 at sqrt(phi - phi_0) = 0, 0.1, 0.2, 0.3, 0.4 (phi_0 = 0.8, Z_0 = 4)
PHI = 0.8 + np.array([0.0, 0.01, 0.04, 0.09, 0.16])
Z = 4.0 + np.array([0.0, 0.5, 1.0, 1.5, 1.6])


def test_xi_from_the_end_points_and_by_least_squares():
    # the paper's: (Z_max - Z_0)/(phi_max - phi_0)^0.5 = 1.6 / 0.4
    assert xi_end_points(0.96, 5.6, 0.8, 4.0) == pytest.approx(4.0, rel=1e-14)
    assert math.isnan(xi_end_points(0.8, 4.0, 0.8, 4.0))
    # ours: sum(b (Z - Z_0)) / sum(b^2), b = sqrt(phi - phi_0): 1.34 / 0.30 = 67 / 15
    xi = xi_estimates(PHI, Z, 0.8, 4.0)
    assert xi.end == pytest.approx(4.0, rel=1e-12)
    assert xi.fit == pytest.approx(67 / 15, rel=1e-12)
    assert (xi.phi_end, xi.z_end) == (pytest.approx(0.96), pytest.approx(5.6))
    # the end state is the last sample in step order, NaNs left out
    shuffled = xi_estimates(np.append(PHI, np.nan), np.append(Z, 7.0), 0.8, 4.0)
    assert shuffled.end == pytest.approx(4.0)


# ------------------------------------------------------------------ phi

def test_phi_on_current_and_on_undeformed_areas():
    # two particles that lost 10 % and 20 % of their area, in a 2 x 2 box
    snap = snapshots.pair_snapshot(2, [], [], box=(0.0, 2.0, 0.0, 2.0)).replace(
        area=[0.9, 0.8], area_initial=[1.0, 1.0])
    values = thermo_values(snap, ["phi", "phi_initial"])
    assert values == {"phi": pytest.approx(1.7 / 4), "phi_initial": pytest.approx(2.0 / 4)}


# ------------------------------------------------------------------ Z_0 and P_c

# particles 0..3; 0 and 2 touch the left / right walls; 1 touches the bottom
# wall without force: contacts 0: L, 1, 2, 3; 1: 0, 2, 3; 2: 0, 1, 3, R; 3: 0, 1, 2
WALL_L, WALL_R, WALL_B = -1, -2, -3
PAIRS = [(0, WALL_L), (0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3), (2, WALL_R), (1, WALL_B)]
FORCES = [1.0] * 8 + [0.0]


def network():
    return force_network(snapshots.pair_snapshot(4, PAIRS, FORCES))


def test_coordination_with_and_without_wall_contacts():
    z = coordination(network())
    # N_p = 4, N_pp = 6, N_pw = 2: Z = (12 + 2)/4, Z_pp = 12/4 (they differ by N_pw/N_p),
    # Z_Nc = 2 (6 + 2)/4
    assert (z["N_p"], z["N_pp"], z["N_pw"]) == (4, 6, 2)
    assert (z["Z"], z["Z_pp"], z["Z_Nc"]) == (3.5, 3.0, 4.0)
    assert thermo_values(snapshots.pair_snapshot(4, PAIRS, FORCES), ["Z", "Z_pp", "Z_Nc"]) == \
        {"Z": 3.5, "Z_pp": 3.0, "Z_Nc": 4.0}


def test_connectivity_over_all_and_over_interior_particles():
    net = network()
    np.testing.assert_array_equal(touching_wall(net), [True, False, True, False])
    c, count, p_c = connectivity(net)
    np.testing.assert_array_equal(count, [0, 0, 0, 2, 2])      # 1, 3: three; 0, 2: four
    assert float(c @ p_c) == 3.5                                 # Z
    c, count, p_c = connectivity(net, interior=True)
    np.testing.assert_array_equal(count, [0, 0, 0, 2, 0])      # 1 and 3 only
    np.testing.assert_array_equal(p_c, [0, 0, 0, 1, 0])
    header, rows = compute_table("connectivity", snapshots.pair_snapshot(4, PAIRS, FORCES))
    assert [dict(zip(header, r))["P_c_interior"] for r in rows] == [0, 0, 0, 1.0, 0]


def test_interior_connectivity_without_interior_particles_is_nan():
    net = force_network(snapshots.pair_snapshot(2, [(0, 1), (0, WALL_L), (1, WALL_R)],
                                                [1.0, 1.0, 1.0]))
    _, count, p_c = connectivity(net, interior=True)
    assert count.sum() == 0 and np.all(np.isnan(p_c))


# ------------------------------------------------------------------ the local strain

def strain_snapshot():
    """Four particles, <d> = 1.1. At jamming, centres (0, 0), (1.1, 0), (2.2, 0),
    (1.1, 1) and contacts 0-1, 1-2 (l_0 = 1.1) and 2-3 (l_0 = sqrt(2.21)).
    Now: centres (0, 0), (1, 0), (2, 0), (1, 0.8), contacts 0-1, 1-2 (l = 1,
    persisting) and 1-3 (l = 0.8, new; its centres were 1 apart at jamming);
    2-3 has opened."""
    centre = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 0.8]]
    snap = snapshots.pair_snapshot(4, [(0, 1), (1, 2), (1, 3)], [1.0, 1.0, 1.0], centre=centre)
    return snap.replace(diameter=[1.0, 1.2, 1.0, 1.2],
                        centre_jam=[[0.0, 0.0], [1.1, 0.0], [2.2, 0.0], [1.1, 1.0]],
                        jam_pairs=[[0, 1], [2, 1], [2, 3]],
                        jam_branch_length=[1.1, 1.1, math.sqrt(2.21)])


def test_local_strain_by_each_definition():
    snap = strain_snapshot()
    ls = local_strains(snap, force_network(snap))
    ln = math.log
    assert (ls.n_pairs, ls.n_persist, ls.n_jam) == (3, 2, 3)
    # ours: l_0 the two centres' distance at jamming, also for the new contact 1-3
    assert ls.eps_l == pytest.approx((2 * ln(1 / 1.1) + ln(0.8 / 1.0)) / 3, rel=1e-13)
    # the paper's <ln(l/<d>)>, over every current contact and over the persisting ones
    assert ls.paper == pytest.approx((2 * ln(1 / 1.1) + ln(0.8 / 1.1)) / 3, rel=1e-13)
    assert ls.paper_persist == pytest.approx(ln(1 / 1.1), rel=1e-13)
    # at jamming, over the contacts then: ln(1.1/1.1) twice and ln(sqrt(2.21)/1.1)
    assert ls.paper_jam == pytest.approx(ln(math.sqrt(2.21) / 1.1) / 3, rel=1e-13)
    # from jamming on the persisting contacts: their paper value less theirs at jamming
    assert ls.persist == pytest.approx(ln(1 / 1.1), rel=1e-13)
    assert ls.persist == pytest.approx(ls.paper_persist - ln(1.1 / 1.1))


def test_local_strain_keywords_and_compute_columns():
    snap = strain_snapshot()
    ls = local_strains(snap, force_network(snap))
    ctx = AnalysisContext(snap)
    values = thermo_values(ctx, ["eps_l", "eps_l_paper", "eps_l_paper_persist", "eps_l_persist"])
    assert values == {"eps_l": ls.eps_l, "eps_l_paper": ls.paper,
                      "eps_l_paper_persist": ls.paper_persist, "eps_l_persist": ls.persist}
    header, rows = compute_table("local_strain", ctx)
    row = dict(zip(header, rows[0]))
    assert (row["eps_l"], row["n_pairs"], row["n_persist"]) == (ls.eps_l, 3, 2)
    assert (row["eps_l_paper"], row["eps_l_paper_jam"]) == (ls.paper, ls.paper_jam)
    # no contact known from jamming: nothing persists
    bare = snap.replace(jam_pairs=np.zeros((0, 2), int), jam_branch_length=[])
    assert math.isnan(thermo_values(bare, ["eps_l_persist"])["eps_l_persist"])


# ------------------------------------------------------------------ the jammed state

def test_the_reference_records_the_jammed_contacts_with_their_lengths():
    ref = Reference(diameter=np.ones(3), n_sides=np.zeros(3, int), area_initial=np.ones(3),
                    centre_jam=np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 0.0]]))
    assert ref.jam_pairs.shape == (0, 2)
    ref.set_jam_pairs([[0, 1], [1, 2]])
    np.testing.assert_allclose(ref.jam_branch_length, [5.0, 4.0])


def read_rows(path):
    with open(path, newline="") as handle:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(handle)]


def test_a_jammed_scene_records_both_z0_and_its_contacts(tmp_path):
    """12 pentagons jammed under a stress, two soft steps (~3 s): run.json's Z_0
    by each count, the contacts at jamming, and phi_initial = phi_0 V_0 / V."""
    from deckrun.driver.observe import current_box
    from deckrun.interpreter import Interpreter

    deck = ("seed 3\nmaterial m neohookean E 1e6 nu 0.45 density 1000\n"
            "particles create 12 shape polygon 5 diameter 1e-3 material m\n"
            "walls box\nprepare jam stress 100\ncompress isotropic inertial 1e-2\n"
            "thermo 1 step phi phi_initial Z Z_pp eps_l eps_l_paper eps_l_paper_persist "
            "eps_l_persist\ncompute ls local_strain every 1\ncompute z coordination every 1\n"
            "run 2\n")
    interp = Interpreter(output_dir=tmp_path, stdout=io.StringIO())
    interp.run_text(deck, "t.deck")
    interp.close()
    scene = interp.sim.scene
    info = json.loads((tmp_path / "run.json").read_text())
    rows, ls, z = (read_rows(tmp_path / name) for name in ("thermo.csv", "ls.csv", "z.csv"))
    jam = rows[0]                                   # the jammed state, just softened
    # Z_0 = (2 N_pp + N_pw) / N_p and Z_pp_0 = 2 N_pp / N_p of the jammed network
    n_p, n_pp, n_pw = z[0]["N_p"], z[0]["N_pp"], z[0]["N_pw"]
    assert n_pw > 0
    assert info["Z_jam"] == pytest.approx((2 * n_pp + n_pw) / n_p, rel=1e-15)
    assert info["Z_pp_jam"] == pytest.approx(2 * n_pp / n_p, rel=1e-15)
    assert info["Z_Nc_jam"] == pytest.approx(2 * (n_pp + n_pw) / n_p, rel=1e-15)
    assert (info["Z_jam"], info["Z_pp_jam"]) == (jam["Z"], jam["Z_pp"])
    # the contacts at jamming with their lengths then; at jamming they all persist
    ref = scene.ref
    assert ref.jam_pairs.shape[0] == ls[0]["n_persist"] == ls[0]["n_pairs"] > 0
    np.testing.assert_allclose(ref.jam_branch_length, np.linalg.norm(
        ref.centre_jam[ref.jam_pairs[:, 0]] - ref.centre_jam[ref.jam_pairs[:, 1]], axis=1))
    assert jam["eps_l_persist"] == 0.0 and jam["eps_l"] == 0.0
    assert jam["eps_l_paper"] == jam["eps_l_paper_persist"] == pytest.approx(
        ls[0]["eps_l_paper_jam"], rel=1e-12)
    # phi_initial: phi_0 at jamming, then phi_0 V_0 / V (the particles' own areas shrink)
    assert jam["phi"] == jam["phi_initial"] == pytest.approx(info["phi_jam"], rel=1e-12)

    def area(box):
        return (box[1] - box[0]) * (box[3] - box[2])

    now = current_box(scene.engine, ref)
    assert rows[-1]["phi_initial"] == pytest.approx(
        info["phi_jam"] * area(scene.jam.box) / area(now), rel=1e-12)
    assert rows[-1]["phi_initial"] > rows[-1]["phi"]
