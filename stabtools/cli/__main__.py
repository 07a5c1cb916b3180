"""``python -m stabtools.cli``: the same entry point as the ``stabtools`` command."""

import sys

from stabtools.cli.main import console

sys.exit(console())
