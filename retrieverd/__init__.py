"""The retriever/coordinator state machine (``core``), sans-IO, and the ``retrieverd`` daemon around it
(``daemon``)."""
