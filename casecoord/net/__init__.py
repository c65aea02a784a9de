"""The daemons' I/O layer over Eclipse Zenoh: the bus, the transport of messages, the daemon base and the
team's configuration."""
