"""Layer 9 — cli: ``stabtools <command> ...``, one module per subcommand (``analyze``, ``ring``, ``regions``,
``simulate``, ``report``, ``bench``) over the public functions; ``main`` dispatches.

May import every other layer; nothing imports it.
"""

from stabtools.cli.main import console, main

__all__ = ["console", "main"]
