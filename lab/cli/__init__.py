"""The ``casecoord`` command line (``lab.cli.main``): one module per command group, each holding its commands' parsers
beside their handlers, and ``common`` for what they share."""
