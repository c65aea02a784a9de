"""The checks of the team: the failover's deterministic simulation, fuzzing, the intruder."""
