"""The lab's simulations in one process: the engine, experiments 1 and 2, the scenarios, sweeps."""
