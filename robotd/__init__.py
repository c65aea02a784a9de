"""The per-robot daemon (default behaviour state machine and skills); built in a later issue."""
