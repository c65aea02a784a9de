"""The robot-soccer domain, sans-IO: what a robot perceives and commands, walking, the ball model, the
GameController's data and the state machines' shared parts."""
