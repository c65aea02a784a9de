"""The simulated field: physics, the referee, the senses, the frames fieldsim sends."""
