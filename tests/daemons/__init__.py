"""The daemons as processes: lockstep games, bounds, crashes, reloads, failover, the GameController."""
