"""The robot: its default state machine (``core``), the skill layer (``skills``) and the implicit, role-based
behaviours (``implicit``), all sans-IO, and the ``robotd`` daemon around them (``daemon``)."""

from casecoord.accel import extend

__path__ = extend(__path__, __name__)  # the compiled modules, when they match their sources (casecoord.accel)
