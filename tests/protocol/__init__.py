"""The protocol, sans-IO: the wire format, the messenger, authentication, the budget, presence."""
