"""The retriever/coordinator state machine (``core``), sans-IO. The Zenoh daemon around it comes in a later
issue."""
