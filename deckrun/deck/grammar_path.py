"""Where the grammar files are, and where lark may cache the compiled parsers.

The grammar lives at the top of the repository (``grammar/deck.lark``,
``grammar/expr.lark``).  ``deckrun/deck/grammar`` is a tracked symlink to
``../../grammar`` and ``pyproject.toml`` lists ``grammar/*.lark`` as package
data of ``deckrun.deck``: an editable install reads the files through the
symlink, and a wheel build (``pip install .``) follows the symlink and copies
the files into ``site-packages/deckrun/deck/grammar/``.  One path therefore
works for both kinds of install; the fallback below covers a checkout whose
symlink was lost (e.g. unpacked on a filesystem without symlinks).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

_PACKAGED = Path(__file__).resolve().parent / "grammar"
_CHECKOUT = Path(__file__).resolve().parents[2] / "grammar"


def grammar_file(name: str) -> Path:
    """Path of grammar file ``name`` (e.g. ``"deck.lark"``); raises FileNotFoundError."""
    for folder in (Path(__file__).parent / "grammar", _PACKAGED, _CHECKOUT):
        candidate = folder / name
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"deckrun grammar file {name!r} is missing from the installation")


def cache_file(name: str, grammar_text: str) -> str | bool:
    """A writable cache path for lark's ``cache=`` argument, keyed by the grammar text.

    Uses ``$XDG_CACHE_HOME/deckrun`` (default ``~/.cache/deckrun``), else the
    temporary folder; never the (possibly read-only) package folder.  Returns
    ``True`` (lark's own temp-file cache) when no folder is writable.
    """
    import lark

    key = hashlib.sha256((lark.__version__ + grammar_text).encode()).hexdigest()[:16]
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    for folder in (os.path.join(base, "deckrun"), os.path.join(tempfile.gettempdir(), "deckrun-cache")):
        try:
            os.makedirs(folder, exist_ok=True)
            if os.access(folder, os.W_OK):
                return os.path.join(folder, f"{name}-{key}.lark-cache")
        except OSError:
            continue
    return True
