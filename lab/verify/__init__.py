"""Checking the team: deterministic simulation of the failover, invariants, fuzzing, intruders, failover
over the real daemons, and the README's figures before and after a change."""
