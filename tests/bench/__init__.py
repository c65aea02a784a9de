"""The pieces of the benchmarks that decide their results."""
