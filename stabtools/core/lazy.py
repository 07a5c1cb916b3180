"""A module imported on its first attribute access: ``from stabtools.core.lazy import sympy as sp``.

sympy's import costs about 0.5 s of CPU, more than a whole warm ``stabtools simulate`` run needs once the laws'
numeric artefacts are cached on disk (:mod:`stabtools.models.numerics`).  Modules on that path therefore bind
``sp`` to a :class:`LazyModule` instead of importing sympy: ``sp.Symbol`` imports sympy then (once per process)
and every later lookup is an ordinary attribute read (the proxy copies what it resolved into its own
``__dict__``).

May import: nothing of stabtools.
"""

from __future__ import annotations

import importlib
import sys

__all__ = ["LazyModule", "sympy", "is_loaded"]


class LazyModule:
    """A stand-in for the module ``name``, imported when one of its attributes is first read.

    Parameters
    ----------
    name : str
        The module's import name (e.g. ``"sympy"``).
    """

    def __init__(self, name: str):
        self.__dict__["_lazy_name"] = name

    def __getattr__(self, attr: str):
        module = importlib.import_module(self.__dict__["_lazy_name"])
        value = getattr(module, attr)
        self.__dict__[attr] = value  # later reads of this name skip __getattr__
        return value

    def __repr__(self) -> str:
        state = "loaded" if is_loaded(self.__dict__["_lazy_name"]) else "not loaded yet"
        return f"<lazy module {self.__dict__['_lazy_name']!r} ({state})>"


def is_loaded(name: str) -> bool:
    """Whether the module ``name`` has been imported in this process.

    Parameters
    ----------
    name : str
        Import name.

    Returns
    -------
    bool
    """
    return name in sys.modules


#: sympy, imported on first use.
sympy = LazyModule("sympy")
