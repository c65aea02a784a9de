"""The configuration files and their models."""
