"""The coach's tools: trying a play, the per-case table, coverage."""
