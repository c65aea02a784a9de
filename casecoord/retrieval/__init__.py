"""Case retrieval (docs/retrieval.md): a vectorised :class:`Retriever` and a plain-Python reference that agree."""

from casecoord.retrieval.common import Candidate, Query, Robot, adapted_actions, adapted_positions
from casecoord.retrieval.reference import Verdict, evaluate
from casecoord.retrieval.reference import retrieve as reference_retrieve
from casecoord.retrieval.vector import Ranking, Retriever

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
