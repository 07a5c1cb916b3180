"""Every public callable documents every parameter (numpydoc), and functions document what they return.

Like python-control's ``test_docstrings``: walk the ``__all__`` of every module of the package (the logic of
``tools/doccov.py``), parse each docstring with numpydoc's ``docscrape`` and compare the documented names
with the signature.  ``*args`` / ``**kwargs`` must be documented as ``*args`` / ``**kwargs``.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import sys
import types
import warnings

import pytest

import stabtools

docscrape = pytest.importorskip("numpydoc.docscrape", reason="numpydoc is not installed")

# Modules of colleagues' areas (checked like every other module; extend as new modules appear).
COLLEAGUE_MODULES = (
    "stabtools.sim",
    "stabtools.report.build",
    "stabtools.report.simsections",
    "stabtools.report.context",
    "stabtools.studies.validation",
)

# Callables whose docstrings were incomplete when the docstring test was added; they live in modules
# being edited by colleagues (the numba kernel work in sim/, and bench/sim.py which times it), so they are
# allowed here until the lead completes them.  Remove an entry once it is documented (the test fails on a
# stale entry, so the list can only shrink).
PENDING: set[str] = set()


def _modules():
    for info in pkgutil.walk_packages(stabtools.__path__, "stabtools."):
        if ".__main__" in info.name:
            continue
        importlib.import_module(info.name)
        yield sys.modules[info.name]


def public_callables(modules):
    """``(qualified name, callable)`` for the functions, classes and public methods of each ``__all__``."""
    seen = set()
    for mod in modules:
        for name in getattr(mod, "__all__", None) or ():
            obj = getattr(mod, name, None)
            if not (inspect.isfunction(obj) or inspect.isclass(obj)):
                continue
            if getattr(obj, "__module__", "") != mod.__name__:
                continue
            key = f"{obj.__module__}.{obj.__qualname__}"
            if key in seen:
                continue
            seen.add(key)
            yield key, obj
            if inspect.isclass(obj):
                for attr, value in vars(obj).items():
                    if not attr.startswith("_") and inspect.isfunction(value):
                        yield f"{key}.{attr}", value


def problems(obj) -> list[str]:
    """What the docstring of ``obj`` lacks: undocumented parameters, a missing Returns section."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        is_class = inspect.isclass(obj)
        doc = docscrape.ClassDoc(obj) if is_class else docscrape.FunctionDoc(obj)
    documented = set()
    sections = ("Parameters", "Attributes") if is_class else ("Parameters",)
    for section in sections:
        for p in doc[section]:
            documented |= {n.strip() for n in p.name.split(",")}
    try:
        params = inspect.signature(obj).parameters.values()
    except (TypeError, ValueError):
        params = ()
    out = []
    for p in params:
        if p.name in ("self", "cls"):
            continue
        name = {p.VAR_POSITIONAL: f"*{p.name}", p.VAR_KEYWORD: f"**{p.name}"}.get(p.kind, p.name)
        alternatives = {name, name.lstrip("*")}
        if not alternatives & documented:
            out.append(f"parameter {name!r} not documented")
    if not is_class and not (doc["Returns"] or doc["Yields"]):
        out.append("no Returns section")
    return out


ALL = dict(public_callables(_modules()))


def test_walk_finds_the_package():
    assert len(ALL) > 300
    assert "stabtools.linear.linearization.linearize" in ALL
    for prefix in COLLEAGUE_MODULES:
        assert any(k.startswith(prefix + ".") for k in ALL), prefix


@pytest.mark.parametrize("name", sorted(set(ALL) - PENDING))
def test_parameters_and_returns_documented(name):
    assert problems(ALL[name]) == [], name


def test_pending_entries_are_not_stale():
    """A PENDING entry that is now complete (or gone) must be removed from the list."""
    stale = sorted(n for n in PENDING if n not in ALL or not problems(ALL[n]))
    assert stale == [], f"remove from PENDING: {stale}"


def test_check_fails_on_an_undocumented_function():
    def undocumented(speed, gap, *args, **kwargs):
        """Something.

        Parameters
        ----------
        speed : float
            Speed [m/s].
        """
        return speed

    def complete(speed, **options):
        """Something.

        Parameters
        ----------
        speed : float
            Speed [m/s].
        **options
            Forwarded.

        Returns
        -------
        float
        """
        return speed

    assert problems(undocumented) == [
        "parameter 'gap' not documented",
        "parameter '*args' not documented",
        "parameter '**kwargs' not documented",
        "no Returns section",
    ]
    assert problems(complete) == []
    mod = types.ModuleType("fake")
    mod.__all__ = ["undocumented"]
    undocumented.__module__ = "fake"
    mod.undocumented = undocumented
    expected = "fake.test_check_fails_on_an_undocumented_function.<locals>.undocumented"
    assert [k for k, _ in public_callables([mod])] == [expected]
