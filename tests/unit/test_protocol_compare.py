"""Cases prepared two ways set side by side
(:mod:`deckrun.plots.protocol_compare`), on synthetic cases."""

import dataclasses
import math

from deckrun.plots.protocol_compare import preparation, protocol_tables_markdown
from deckrun.plots.study_page import CaseValues

NAN = math.nan


def case(seed, z_jam, jam_mu=NAN, mu=0.4):
    fields = {f.name: NAN for f in dataclasses.fields(CaseValues)}
    fields.update(name=f"c{seed}", shape="pentagons", mu=mu, done=True, resumed=False,
                  soft_steps=0, fit_note="", n_particles=100, seed=seed, formulation="T3-ANP",
                  z_jam=z_jam, jam_mu=jam_mu, end={"phi": NAN, "Z": NAN},
                  at_phi={0.95: {"gamma": NAN}}, p_over_psd={1e-3: NAN})
    return CaseValues(**fields)


def test_the_preparation_names_the_jamming_friction():
    assert preparation(case(1, 3.0)) == "jammed at mu 0.4"
    assert preparation(case(1, 4.0, jam_mu=0.0)) == "jammed at mu 0"


def test_pairs_by_seed_and_the_difference_of_the_means():
    reference = [case(1, 3.0), case(2, 3.2), case(3, 3.1)]
    switched = [case(1, 4.0, 0.0), case(2, 4.1, 0.0), case(3, 3.9, 0.0), case(9, 5.0, 0.0)]
    text = protocol_tables_markdown(switched, reference)
    # seed 9 has no partner; means 3.10 and 4.00, both SDs 0.10: t = 0.9 / sqrt(2/300)
    assert "| pentagons, mu 0.4 | jammed at mu 0.4 | 3 | - | 3.10 ± 0.10 |" in text
    assert "| pentagons, mu 0.4 | jammed at mu 0 | 3 | - | 4.00 ± 0.10 |" in text
    assert f"+0.90 (+{0.9 / math.sqrt(0.02 / 3):.1f}), yes" in text
    assert protocol_tables_markdown(reference, reference) == ""     # the same preparation
