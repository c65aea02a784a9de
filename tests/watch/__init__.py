"""Watching a run: the scene, Foxglove logs and the live view, the replay in a real browser."""
