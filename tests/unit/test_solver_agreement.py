"""The agreement table of benchmarks/solver_agreement.py: values at a P/E mark
are interpolated in ln P/E between the rows around its first crossing, and
each criterion counts as failed only beyond its limit."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from benchmark_scripts import load_benchmark

agreement = load_benchmark("solver_agreement")


def write_thermo(path: Path, pe, phi, z, gamma, ratio=1.0):
    """A thermo.csv with P = 100 PE / 1e-4 and P_stress = ratio P."""
    lines = ["step,phi,P,P_stress,PE,Z,gamma"]
    for k, (e, f, zz, g) in enumerate(zip(pe, phi, z, gamma)):
        p = e * 1e6
        lines.append(f"{10 * k},{f},{p},{ratio * p},{e},{zz},{g}")
    path.mkdir(parents=True, exist_ok=True)
    (path / "thermo.csv").write_text("\n".join(lines) + "\n")


PE = [1e-4, 2e-3, 2e-2, 0.08, 0.2, 0.4]


def test_values_at_a_mark_are_linear_in_log_pe(tmp_path):
    write_thermo(tmp_path / "a", PE, [0.80, 0.84, 0.88, 0.92, 0.96, 0.99],
                 [4.0, 4.2, 4.6, 5.0, 5.4, 5.8], [0.7] * 6)
    cols = agreement.read_thermo(tmp_path / "a")
    v = agreement.at_mark(cols, 1e-2)
    w = (math.log(1e-2) - math.log(2e-3)) / (math.log(2e-2) - math.log(2e-3))
    assert v["phi"] == pytest.approx(0.84 + w * 0.04)
    assert v["Z"] == pytest.approx(4.2 + w * 0.4)
    assert v["ratio"] == pytest.approx(1.0)
    assert agreement.at_mark(cols, 0.5) is None


def test_a_run_within_the_limits_agrees_and_one_beyond_fails(tmp_path):
    base = ([0.80, 0.84, 0.88, 0.92, 0.96, 0.99], [4.0, 4.2, 4.6, 5.0, 5.4, 5.8], [0.7] * 6)
    write_thermo(tmp_path / "ref", PE, *base)
    near = ([f + 0.0015 for f in base[0]], [z - 0.2 for z in base[1]], [0.72] * 6)
    write_thermo(tmp_path / "near", PE, *near)
    rows, failed = agreement.agreement_rows([tmp_path / "ref", tmp_path / "near"])
    assert failed == 0
    assert len(rows) == 2 * len(agreement.MARKS)
    far = ([f + 0.0025 for f in base[0]], base[1], [0.7] * 6)
    write_thermo(tmp_path / "far", PE, *far, ratio=1.02)
    rows, failed = agreement.agreement_rows([tmp_path / "ref", tmp_path / "far"])
    # phi beyond 0.002 at every mark; P_stress/P off by 2 % at every mark
    assert failed == 2 * len(agreement.MARKS)
