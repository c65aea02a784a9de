"""The launcher: where the daemons run and how they are scheduled."""
