"""Configuration: every settings model and its validators.

``field``, ``retrieval``: the TOML files ``field.toml`` and ``retrieval.toml``; ``coordination``: a case
execution's timeouts and tolerances; ``network``: the network model, the messaging modes, the message budget and
how a daemon joins Zenoh; ``teamfile``: ``team.toml``; ``loading``: reading TOML into a model with errors that
name the file and key; ``args``: the command-line values every console script checks. The models hold no
behaviour beyond their validators: the code that uses them lives in the layers above (docs/architecture.md).
"""
