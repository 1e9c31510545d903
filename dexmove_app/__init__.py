"""The DexMove application shell (above the tasks): the ``dexmove`` CLI, the Textual TUI, evaluation and
its reports, ``dexmove doctor``, the dry run and the construction of rigs from configs. The DexMove stack
itself is the :mod:`dexmove` package."""

from dexmove import __version__

__all__ = ["__version__"]
