"""The team as real processes: team files, supervision, the router, ``casecoord up``, the experiments over
Zenoh, the scripted GameController."""
