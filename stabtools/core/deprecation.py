"""Renamed public keywords: the old spelling keeps working for one release, with a :class:`DeprecationWarning`.

Layer ``core``: the standard library only.  The project's one vocabulary (``CHANGELOG.md``, "One vocabulary")
renamed a few keywords; :func:`renamed_keywords` maps each old keyword to the new one and warns, so callers
have one release to move.  The wrapped function keeps its signature (``inspect.signature`` follows
``__wrapped__``), so the docstring test and the documentation show the new names only.
"""

from __future__ import annotations

import functools
import warnings

__all__ = ["renamed_keywords", "REMOVAL_VERSION"]

#: The release in which the old spellings stop working.
REMOVAL_VERSION = "0.3"


def renamed_keywords(**renames: str):
    """Decorator: accept each old keyword ``old=new`` of ``renames`` as ``new``, with a DeprecationWarning.

    Parameters
    ----------
    **renames : str
        ``old_name="new_name"`` for every renamed keyword of the decorated function.

    Returns
    -------
    callable
        A decorator; the decorated function raises :class:`TypeError` (as Python does for a repeated
        argument) when both spellings are given.

    Examples
    --------
    >>> import warnings
    >>> @renamed_keywords(wmax="frequency_max")
    ... def f(*, frequency_max=1.0):
    ...     return frequency_max
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     value = f(wmax=2.0)
    >>> value, caught[0].category.__name__
    (2.0, 'DeprecationWarning')
    >>> print(caught[0].message)
    f(wmax=...) is deprecated; use frequency_max=... (the old name is removed in 0.3)
    """

    def decorate(func):
        @functools.wraps(func)
        def wrapper(*args, **kwargs):
            for old, new in renames.items():
                if old in kwargs:
                    if new in kwargs:
                        raise TypeError(f"{func.__name__}() got both {old!r} (deprecated) and {new!r}")
                    warnings.warn(f"{func.__name__}({old}=...) is deprecated; use {new}=... (the old name is "
                                  f"removed in {REMOVAL_VERSION})", DeprecationWarning, stacklevel=2)
                    kwargs[new] = kwargs.pop(old)
            return func(*args, **kwargs)

        wrapper.__renamed_keywords__ = dict(renames)
        return wrapper

    return decorate
