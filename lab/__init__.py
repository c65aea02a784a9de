"""Runs trials and games, makes reports, and owns the ``casecoord`` command line."""
