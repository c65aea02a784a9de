"""Benchmarks: each prints a readable table and, with ``--json``, one JSON object of its figures as the last line.
Run them from the repository as modules, ``python -m bench.NAME`` (docs/benchmarks.md).

Every benchmark measures what ``make run`` runs: the compiled hot modules when they are built from these sources
(:func:`casecoord.accel.enable`, called here, before a benchmark imports them).
"""

from casecoord import accel

accel.enable()
