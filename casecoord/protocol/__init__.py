"""What goes over the network, sans-IO: the messages and their wire form, the message endpoint, the
network model, authentication, the message budget, presence."""
