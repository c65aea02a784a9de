"""The field simulator daemon (physics, localisation, perception, referee); built in a later issue."""
