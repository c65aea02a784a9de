"""Case retrieval (docs/retrieval.md): the query, adaptation and the ranking rule (``common``), a plain-Python
reference (``reference``) and the vectorised :class:`~casecoord.retrieval.vector.Retriever` (``vector``, numpy)
that agree, and a retrieved case made concrete for one situation (``plan``). A robot's daemon needs only
``common`` and ``plan``: numpy (13 MB of a daemon's memory) is loaded by the coordinator alone."""
