"""Watching a run: the scene, the HTML replay, Foxglove, the live view, status, logs, pictures."""
