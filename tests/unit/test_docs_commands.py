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


@pytest.mark.parametrize("name", sorted(n for n in REGISTRY if n != "include"))
def test_example_validates(name):
    Interpreter(check=True).run_text(PREAMBLE + REGISTRY[name].example + "\n", f"example:{name}")
