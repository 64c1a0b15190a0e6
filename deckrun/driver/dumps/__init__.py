"""Dump styles (``dump KIND``): one module per style, each registering
itself in :mod:`deckrun.driver.dumps.registry`; importing this package loads
the built-in ones (particles, contacts, walls, in that order).

The styles import the VTK writers and the engine observation only when they
write, so the ``dump`` command (which takes its KIND choices from here)
loads neither.
"""

# importing the style modules registers them, in the dump command's order
from deckrun.driver.dumps import particles, contacts, walls  # noqa: F401, I001
from deckrun.driver.dumps.registry import DUMP_STYLES, DumpStyle, dump_style, dump_style_names, register

__all__ = ["DUMP_STYLES", "DumpStyle", "dump_style", "dump_style_names", "register"]
