"""docs/commands.md is generated from the schemas and must be current;
every command is fully documented and its example validates."""

from pathlib import Path

import pytest

from deckrun.commands.docgen import generate
from deckrun.commands.registry import load_all
from deckrun.interpreter import Interpreter

ROOT = Path(__file__).resolve().parents[2]
REGISTRY = load_all()


def test_commands_md_is_current():
    committed = (ROOT / "docs" / "commands.md").read_text()
    assert committed == generate(), ("docs/commands.md is stale: run "
                                     "'python -m deckrun.commands.docgen > docs/commands.md'")


def test_every_issue_command_is_registered():
    wanted = {"units", "seed", "material", "particles", "mesh", "friction", "walls", "solver", "prepare",
              "compress", "thermo", "dump", "run", "timestep", "gravity", "particle", "wall", "compute",
              "write_restart", "read_restart", "variable", "include", "label", "jump", "next", "if",
              "print", "log", "echo", "quit"}
    assert wanted <= set(REGISTRY)


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_command_is_documented(name):
    cls = REGISTRY[name]
    assert cls.summary() and cls.example and cls.lammps and cls.lmgc90
    assert all(line.startswith(name) for line in cls.syntax())


PREAMBLE = ("material rubber neohookean E 1e6\nvariable mu index 0.4\nvariable i index 5\n"
            "variable E equal 1e6\n")


#: a grain mesh (the unit square as two counter-clockwise triangles)
SQUARE_MSH = ("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 1 1 0\n"
              "4 0 1 0\n$EndNodes\n$Elements\n2\n1 2 2 0 1 1 2 3\n2 2 2 0 1 1 3 4\n$EndElements\n")


@pytest.fixture(scope="module")
def example_files(tmp_path_factory):
    """The input files the examples name (--check reads them): a grain mesh,
    a packing CSV and a restart file."""
    import shutil

    folder = tmp_path_factory.mktemp("examples")
    (folder / "grains").mkdir()
    for name in ("L.msh", "grains/L.msh"):
        (folder / name).write_text(SQUARE_MSH)
    (folder / "packing.csv").write_text("x,y,diameter,angle,shape\n0,0,1e-3,0,disk\n"
                                        "2e-3,0,1e-3,0.5,mesh L\n")
    shutil.copy(ROOT / "tests" / "unit" / "data" / "format2_resume_step8.restart",
                folder / "jammed.restart")
    return folder


@pytest.mark.parametrize("name", sorted(n for n in REGISTRY if n != "include"))
def test_example_validates(name, example_files):
    Interpreter(check=True, output_dir=example_files).run_text(
        PREAMBLE + REGISTRY[name].example + "\n", f"example:{name}", folder=example_files)
