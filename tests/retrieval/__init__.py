"""Retrieval: the reference and the vectorised implementation, and that they agree."""
