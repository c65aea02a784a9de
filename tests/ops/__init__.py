"""The deploy files, checked."""
