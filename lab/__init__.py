"""Runs trials and games, makes reports, and owns the ``casecoord`` command line."""

from casecoord.accel import extend

__path__ = extend(__path__, __name__)  # the compiled modules, when they match their sources (casecoord.accel)
