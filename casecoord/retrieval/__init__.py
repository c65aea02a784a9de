"""Case retrieval (docs/retrieval.md): a vectorised :class:`Retriever` and a plain-Python reference that agree.

The vectorised one (and numpy, 13 MB of a daemon's memory) is imported on first use: a robot's daemon needs
only the case adaptation of :mod:`casecoord.retrieval.common`."""

from typing import TYPE_CHECKING, Any

from casecoord.retrieval.common import Candidate, Query, Robot, adapted_actions, adapted_positions
from casecoord.retrieval.reference import Verdict, evaluate
from casecoord.retrieval.reference import retrieve as reference_retrieve

if TYPE_CHECKING:
    from casecoord.retrieval.vector import Ranking, Retriever


def __getattr__(name: str) -> Any:
    if name in ("Ranking", "Retriever"):
        from casecoord.retrieval import vector

        return getattr(vector, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = [
    "Candidate",
    "Query",
    "Ranking",
    "Retriever",
    "Robot",
    "Verdict",
    "adapted_actions",
    "adapted_positions",
    "evaluate",
    "reference_retrieve",
]
