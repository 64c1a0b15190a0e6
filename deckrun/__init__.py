"""deckrun: input-deck driven simulator of soft-particle assemblies.

Finite elements for deformable particles coupled with non-smooth contact
dynamics (Moreau-Jean time stepping, exact Signorini + Coulomb).

The Python API (``deckrun.api``, docs/python_api.md):

* ``deckrun.run(deck, vars=None, output=None)`` runs a deck as the command
  line does and returns a :class:`~deckrun.results.RunResult` (``thermo`` and
  the computes as pandas DataFrames, ``info`` from run.json, ``dumps``);
* ``deckrun.Simulation(output)`` takes deck commands one by one
  (``sim.command("run 100")``) and gives its state as numpy arrays
  (``sim.state()``);
* mistakes raise ``deckrun.DeckError`` (file, line, col, hint), run-time
  failures ``deckrun.NumericalFailure``.

Importing ``deckrun`` loads none of this (the command line starts fast):
each name is imported on first use.
"""

__version__ = "0.1.0"

#: the API names, imported from their modules on first use
_LAZY = {"Simulation": "deckrun.api", "RunResult": "deckrun.results",
         "DumpSeries": "deckrun.results", "State": "deckrun.driver.state",
         "DeckError": "deckrun.errors", "NumericalFailure": "deckrun.errors"}

__all__ = ["DeckError", "DumpSeries", "NumericalFailure", "RunResult", "Simulation", "State",
           "run", "__version__"]


def __getattr__(name):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'deckrun' has no attribute '{name}'")
    import importlib

    return getattr(importlib.import_module(module), name)


def run(deck, vars=None, output=None, **options):
    """Run a deck as ``deckrun DECK`` does; returns a ``deckrun.RunResult``
    (:func:`deckrun.api.run` gives the options)."""
    from deckrun.api import run as run_deck

    return run_deck(deck, vars, output, **options)
