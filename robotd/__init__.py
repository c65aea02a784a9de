"""The robot: its default state machine (``core``), the skill layer (``skills``) and the implicit, role-based
behaviours (``implicit``), all sans-IO. The Zenoh daemon around them comes in a later issue."""
