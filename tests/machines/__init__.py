"""The robots' and the coordinator's state machines, and the game's around them."""
