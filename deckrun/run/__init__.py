"""The run: a driver (``scene``), the loading protocol, engine observation,
output scheduling, the state as arrays (``state``).

Called, ``deckrun.run(deck, vars=None, output=None)`` runs a deck as the
command line does (:func:`deckrun.api.run`; ``deckrun/__init__.py`` says
why the package is callable).
"""
