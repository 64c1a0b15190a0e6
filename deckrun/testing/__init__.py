"""Fixtures for the tests, the verification pages and the benchmarks -- not
physics input, and never imported by a run.

* :mod:`deckrun.testing.meshes` -- small structured meshes
  (:class:`~deckrun.testing.meshes.FixtureMesh`, the one fixture mesh type:
  the FEM kernels and ``Engine.add_soft_group`` take it like a
  ``ReferenceMesh``): unit square, ring sector, disks, rectangle;
* :mod:`deckrun.testing.scenes` -- synthetic contact scenes (polygon
  boundaries, jittered lattices, rigid transforms and renumberings of a
  ``GeometrySnapshot``) and particle lattices for the Engine;
* :mod:`deckrun.testing.snapshots` -- hand-built analysis ``Snapshot``\\ s with
  known statistics;
* :mod:`deckrun.testing.manufactured` -- a divergence-free manufactured
  solution (locking test);
* :mod:`deckrun.testing.theta_step` -- the theta step of one body without
  contacts (the FEM dynamics reference). The static Newton it builds on is
  product code: :mod:`deckrun.fem.statics`;
* :mod:`deckrun.testing.deck_mutants` -- seeded mutants of the shipped
  decks and what ``deckrun --check`` and a short run make of each (the
  fuzzer ``benchmarks/fuzz_decks.py``).
"""
