"""The in-process experiments: trials, games, the scenarios, sweeps, large teams."""
