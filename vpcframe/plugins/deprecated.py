"""Old module paths kept as thin aliases: importing one warns, naming the public replacement."""

from __future__ import annotations

import importlib
import sys
import warnings


def alias_module(old: str, new: str, public: str) -> None:
    """Make the module ``old`` (being imported) an alias of ``new``, with a
    ``DeprecationWarning`` that tells the importer to use ``public`` instead."""
    warnings.warn(f"{old} is an internal module that moved to {new}; import from {public} "
                  "instead (docs/PLUGINS.md, 'The public API')", DeprecationWarning, stacklevel=3)
    sys.modules[old] = importlib.import_module(new)
