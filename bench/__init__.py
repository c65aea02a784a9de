"""Benchmarks: each prints a readable table and, with ``--json``, one JSON object of its figures as the last line.
Run them from the repository as modules, ``python -m bench.NAME`` (docs/benchmarks.md)."""
