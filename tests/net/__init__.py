"""The network layer over Zenoh, for real: the bus, TCP bounds, TLS, start orders, namespaces, bridges."""
