"""Layer 5 — studies: the paper's experiments (trajectories, TTC table, fundamental diagrams, sensitivity)
and the prediction-vs-simulation validation.

Modules: ``paper_ring`` (the §5.1 ring, the figures' gains, the unstated defaults, shared helpers) →
``trajectories`` (Figs 6, 8), ``ttc`` (Table 2), ``fundamental`` (Figs 7, 9), ``unstated`` (sensitivity to
the unstated horizon, dt and scheme), ``validation`` (ring eigenvalues vs fitted growth rates).  The public
experiment names are re-exported here: ``from stabtools import studies; studies.ttc_table()``.

May import: ``core``, ``models``, ``linear``, ``regions``, ``sim``.
"""

from __future__ import annotations

import stabtools.studies.fundamental as _fundamental
import stabtools.studies.paper_ring as _paper_ring
import stabtools.studies.trajectories as _trajectories
import stabtools.studies.ttc as _ttc
import stabtools.studies.unstated as _unstated
import stabtools.studies.validation as _validation
from stabtools.studies.fundamental import *  # noqa: F403
from stabtools.studies.paper_ring import *  # noqa: F403
from stabtools.studies.trajectories import *  # noqa: F403
from stabtools.studies.ttc import *  # noqa: F403
from stabtools.studies.unstated import *  # noqa: F403
from stabtools.studies.validation import *  # noqa: F403

__all__ = [*_paper_ring.__all__, *_trajectories.__all__, *_ttc.__all__, *_fundamental.__all__, *_unstated.__all__,
           *_validation.__all__]
