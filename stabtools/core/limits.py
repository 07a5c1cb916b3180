"""One resource policy: documented size limits and the validators that apply them before work starts.

Every size a user controls — vehicles, time steps (``duration / dt``), grid points, attacks, sweep sizes,
expression length and depth, spec nesting — is checked against a :class:`Limits` value *before* any array is
allocated, together with a rough estimate of the memory the work would need.  A validator that refuses raises
:class:`~stabtools.core.errors.ParameterError` (a ``ValueError``) with one line that names the field, gives the
estimate and the limit, and says how to raise it, e.g.::

    simulate: 1e+09 s / 0.1 s = 1e+10 steps × 40 vehicles would need ~11.6 TiB with recording on;
    limit 4 GiB (--max-memory)

The defaults (:data:`DEFAULT_LIMITS`) fit a laptop: a few GiB of memory and a few minutes of CPU for the
largest accepted input.  They are configurable per call: the Python validators take ``limits=``
(``Limits(max_memory=8 * GIB)`` or ``DEFAULT_LIMITS.replace(max_steps=10**7)``), and the command line takes
``--max-memory SIZE`` and ``--limit NAME=VALUE`` (repeatable) on every subcommand.  No limit is global state.

These modules import nothing but the standard library, so the command line can validate before it loads numpy.
The policy is split in two modules, both re-exported here (``from stabtools.core.limits import X`` works for
every name): :mod:`stabtools.core.limit_values` (the :class:`Limits` record, :data:`DEFAULT_LIMITS`, size
parsing and formatting, the generic checks) and :mod:`stabtools.core.limit_checks` (the per-area validators).

May import: :mod:`stabtools.core.limit_values`, :mod:`stabtools.core.limit_checks` (standard library only).

=========================  ==============  ===================================================================
limit                      default         what it bounds
=========================  ==============  ===================================================================
``max_memory``             4 GiB           estimated peak memory of one call (``--max-memory``)
``max_vehicles``           100,000         vehicles of one ring (simulation, equilibrium)
``max_dense_vehicles``     1,000           vehicles of a ring whose 2m × 2m Jacobian is eigen-solved densely
``max_batch``              10,000          rings simulated in one batch
``max_steps``              1,000,000       time steps ``duration / dt`` of one simulation
``max_vehicle_steps``      1e9             ``batch × vehicles × steps`` of one simulation
``max_seconds``            600             estimated CPU seconds of one simulation on the engine that would run
                                           it (numpy: ~150 µs per step; compiled kernel: ~50 ns per
                                           vehicle-step, plus ~30 s to compile a kernel not yet cached)
``max_grid_points``        250,000         points of a region grid (``n`` in 1-D, ``n²`` in 2-D)
``max_attacks``            1,000           attacks of one scenario spec
``max_sweep``              10,000          values of one sweep (a scan over a gain or a ring length)
``max_expression_length``  2,000           characters of a model expression
``max_expression_depth``   40              nesting depth of a model expression (brackets, operators, calls)
``max_expression_nodes``   500             syntax-tree nodes of a model expression
``max_function_nesting``   4               transcendental calls (``exp``, ``log``, ``tanh``, …) nested inside
                                           each other
``max_spec_bytes``         1 MiB           size of a scenario spec file
``max_spec_depth``         16              nesting depth of tables and arrays in a scenario spec
=========================  ==============  ===================================================================
"""

from __future__ import annotations

from stabtools.core import limit_checks, limit_values
from stabtools.core.limit_checks import check_attacks as check_attacks
from stabtools.core.limit_checks import check_dense_ring as check_dense_ring
from stabtools.core.limit_checks import check_expression_text as check_expression_text
from stabtools.core.limit_checks import check_grid as check_grid
from stabtools.core.limit_checks import check_nesting as check_nesting
from stabtools.core.limit_checks import check_seconds as check_seconds
from stabtools.core.limit_checks import check_simulation as check_simulation
from stabtools.core.limit_checks import check_spec_text as check_spec_text
from stabtools.core.limit_checks import check_sweep as check_sweep
from stabtools.core.limit_checks import check_vehicles as check_vehicles
from stabtools.core.limit_checks import simulation_memory as simulation_memory
from stabtools.core.limit_checks import simulation_seconds as simulation_seconds
from stabtools.core.limit_values import DEFAULT_LIMITS as DEFAULT_LIMITS
from stabtools.core.limit_values import GIB as GIB
from stabtools.core.limit_values import KIB as KIB
from stabtools.core.limit_values import MIB as MIB
from stabtools.core.limit_values import Limits as Limits
from stabtools.core.limit_values import check_count as check_count
from stabtools.core.limit_values import check_memory as check_memory
from stabtools.core.limit_values import check_positive_int as check_positive_int
from stabtools.core.limit_values import format_bytes as format_bytes
from stabtools.core.limit_values import (
    limit_names as limit_names,
)
from stabtools.core.limit_values import limits_from_items as limits_from_items
from stabtools.core.limit_values import parse_size as parse_size

__all__ = [*limit_values.__all__, *limit_checks.__all__]
