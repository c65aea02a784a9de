"""The retriever/coordinator state machine (``core``), sans-IO, and the ``retrieverd`` daemon around it
(``daemon``)."""

from casecoord.accel import extend

__path__ = extend(__path__, __name__)  # the compiled modules, when they match their sources (casecoord.accel)
