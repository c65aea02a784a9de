"""The vectorised retrieval and the plain-Python reference agree on random problems (hypothesis)."""

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from casecoord.cases.synthetic import synthetic_library
from casecoord.config.retrieval import RetrievalConfig
from casecoord.retrieval.common import Query
from casecoord.retrieval.reference import retrieve as reference_retrieve
from casecoord.retrieval.vector import Retriever

LIBRARIES = {}


def library(name, shipped):
    if name not in LIBRARIES:
        LIBRARIES[name] = shipped if name == "shipped" else synthetic_library(
            400, roles=(1, 2, 3, 4), opponents=(0, 0, 1, 2), seed=7
        )
    return LIBRARIES[name]


coord_x = st.floats(-2700, 2700, allow_nan=False)
coord_y = st.floats(-1800, 1800, allow_nan=False)
near = st.floats(-1500, 1500, allow_nan=False)


@st.composite
def queries(draw):
    bx, by = draw(coord_x), draw(coord_y)
    n = draw(st.integers(1, 7))  # up to an SPL team: more robots than any case has roles
    robots = [(f"r{i}", bx + draw(near), by + draw(near), draw(st.floats(-180, 180))) for i in range(n)]
    k = draw(st.integers(0, 5))
    opponents = [(bx + draw(near), by + draw(near)) for _ in range(k)]
    return Query.make((bx, by), robots, opponents)


def same(a, b):
    assert [c.case_id for c in a] == [c.case_id for c in b]
    for x, y in zip(a, b, strict=True):
        assert (x.n_roles, x.assignment, x.opponent_match, x.offset) == (y.n_roles, y.assignment, y.opponent_match,
                                                                         y.offset)
        assert x.cost == pytest.approx(y.cost, abs=1e-9)
        assert x.q == pytest.approx(y.q, abs=1e-9)
        assert x.similarity == pytest.approx(y.similarity, abs=1e-9)


@pytest.mark.parametrize("name", ["shipped", "synthetic"])
@pytest.mark.parametrize("cost", ["total", "max"])
@pytest.mark.parametrize("dense", [256, 0], ids=["whole-groups", "x-window"])
@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(query=queries(), top=st.integers(1, 4))
def test_vectorised_equals_reference(shipped, name, cost, dense, query, top):
    lib = library(name, shipped)
    config = RetrievalConfig(cost=cost, max_cost=3000.0)
    retriever = Retriever(lib, config, dense=dense)
    expected = reference_retrieve(lib, query, config=config)
    same(retriever.retrieve(query), expected)
    same(retriever.retrieve(query, top=top), expected[:top])  # the partial ordering of the best few
    assert len(retriever.rank(query, top=top)) == len(expected)


def test_random_problems_do_find_candidates(shipped):
    """Guard against a cross-check that only ever compares empty lists."""
    import random

    rng = random.Random(3)
    lib = library("synthetic", shipped)
    retriever = Retriever(lib)
    found = with_opp = many = large = 0
    for _ in range(300):
        bx, by = rng.uniform(-2500, 2500), rng.uniform(-1600, 1600)
        robots = [(str(i), bx + rng.gauss(0, 800), by + rng.gauss(0, 800), 0) for i in range(rng.randint(1, 7))]
        opps = [(bx + rng.gauss(0, 800), by + rng.gauss(0, 800)) for _ in range(rng.randint(0, 3))]
        ranked = retriever.retrieve(Query.make((bx, by), robots, opps))
        found += bool(ranked)
        with_opp += any(c.opponent_match for c in ranked)
        many += len(ranked) > 4  # enough for the partial ordering of top <= 2
        large += len(robots) > 4 and any(c.n_roles < len(robots) for c in ranked)  # robots left out of the case
    assert found > 100 and with_opp > 5 and many > 40 and large > 20
