"""The one base class of every refusal of bad input in antmarch.

Scenes, terrains, threats, plans, options, kwargs, actions, files and budgets are refused with
:class:`InputError` or one of its subclasses, with a message that names the field and the value.
It is a :class:`ValueError`, so ``except ValueError`` keeps working. The command line turns an
``InputError`` into one line on stderr and exit status 2; any other exception is a bug and keeps
its traceback.
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad input, refused with a message naming the field and the value."""


class MissingFileError(InputError, FileNotFoundError):
    """An input file (a checkpoint, a plan, a scene or terrain file) that does not exist.

    Also a :class:`FileNotFoundError`, so ``except FileNotFoundError`` keeps working.
    """


class MissingExtraError(InputError, ImportError):
    """An optional dependency that is not installed; the message gives the ``pip install`` line.

    Also an :class:`ImportError`, so ``except ImportError`` keeps working.
    """
