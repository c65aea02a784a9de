"""The case library: the format, loading and its errors, the symbolic execution of plays."""
