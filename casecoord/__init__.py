"""casecoord: explicit, case-based multi-robot coordination for robot soccer (the shared core library).

Importing it, or any of its modules, defines names and does nothing else (docs/architecture.md).
"""
