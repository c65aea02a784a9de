"""The simulated Four-Legged field: a sans-IO world (physics, holding, noisy kicks), the referee (the paper's
shot classes and resets), every robot's senses (drifting localisation, limited perception), scripted players
and replays. The ``fieldsim`` daemon around it is ``daemon``."""
