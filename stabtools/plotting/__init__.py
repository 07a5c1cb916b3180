"""Plotting: functions ``*_plot(result, *, ax=None) -> Figure`` that only consume results.

matplotlib is imported here and in ``stabtools.report`` only; nothing calls ``show()``.
Submodules: ``linear`` (Bode magnitude), ``regions`` (Figs 3–4), ``simulation`` (Figs 6–9),
``validation`` (prediction vs simulation).
"""
