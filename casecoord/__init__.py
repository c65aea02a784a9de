"""casecoord: explicit, case-based multi-robot coordination for robot soccer (the shared core library)."""
