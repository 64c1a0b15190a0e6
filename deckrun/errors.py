"""Exception types shared by every layer, and the exit codes they map to.

The command line maps these to exit statuses (README, "Exit status"):
``DeckError`` -> 2 (a user mistake in the deck or on the command line),
``NumericalFailure`` -> 3 (a run-time failure).
Anything else is a bug in deckrun and is allowed to show a traceback.
"""

from __future__ import annotations

EXIT_OK = 0
EXIT_DECK_ERROR = 2
EXIT_RUNTIME_ERROR = 3


class DeckrunError(Exception):
    """Base class of every error deckrun reports to a user without a traceback."""

    exit_status = EXIT_RUNTIME_ERROR


class DeckError(DeckrunError):
    """A mistake in the deck text or arguments; carries the source position.

    Attributes
    ----------
    message : str   what is wrong and what was expected
    file, line, col : where (1-based line and column), or None when unknown
    source_line : the line as written; expanded_line: after substitution
    hint : optional "did you mean ..." suggestion
    """

    exit_status = EXIT_DECK_ERROR

    def __init__(self, message, file=None, line=None, col=None,
                 source_line=None, expanded_line=None, expanded_col=None, hint=None):
        super().__init__(message)
        self.message = message
        self.file = file
        self.line = line
        self.col = col
        self.source_line = source_line
        self.expanded_line = expanded_line
        self.expanded_col = expanded_col
        self.hint = hint


class FileAccessError(DeckrunError):
    """A file or folder a deck command reads or writes cannot be opened
    (a folder where a file is wanted, no permission, a full disk): the
    user's environment, reported at the command (exit status 3)."""

    exit_status = EXIT_RUNTIME_ERROR


class NumericalFailure(DeckrunError):
    """The numerics could not continue (Newton or NLGS failed, inverted element,
    non-finite state). The message says which body/element/step and what to change;
    the caller writes the last good state before exiting with status 3."""

    exit_status = EXIT_RUNTIME_ERROR


class NotJammed(NumericalFailure):
    """``prepare jam`` could not meet its jamming criterion within its
    ``max_steps`` steps. The message gives the values each test reached
    against its tolerance and the keywords to change; the last state is
    written before exiting with status 3, as for every NumericalFailure."""
