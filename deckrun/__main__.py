"""``python -m deckrun``: the ``deckrun`` command (deckrun.cli)."""

import sys

from deckrun.cli import main

sys.exit(main())
