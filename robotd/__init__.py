"""The robot: its default state machine (``core``), the skill layer (``skills``) and the implicit, role-based
behaviours (``implicit``), all sans-IO, and the ``robotd`` daemon around them (``daemon``)."""
