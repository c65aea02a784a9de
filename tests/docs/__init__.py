"""The docs: every command runs as written, every link resolves."""
