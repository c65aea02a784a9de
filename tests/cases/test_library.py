"""The shipped case library and library-level behaviour (mirroring, normalisation, digest)."""

import json
import shutil
from collections import Counter

from casecoord.cases.library import library_digest, load_library
from casecoord.cases.model import Case, Kick, Shoot, mirrored, normalised
from casecoord.config.field import FieldConfig
from lab.cli.main import main
from tests.support import CASES, GOOD_CASE


def test_shipped_library_loads_with_required_families(shipped):
    defined = [e for e in shipped.entries if not e.mirrored]
    kinds = Counter((len(e.case.roles), bool(e.case.problem.opponents)) for e in defined)
    assert kinds[(2, False)] >= 44
    assert kinds[(1, False)] >= 1 and kinds[(3, False)] >= 1 and kinds[(4, False)] >= 1
    assert kinds[(2, True)] >= 1
    assert {len(e.case.problem.opponents) for e in defined} >= {0, 1, 2}
    assert all(e.case.description and len(e.case.description) > 20 for e in defined)
    assert len({e.case.description for e in defined}) == len(defined)


def test_shipped_two_robot_plays_cover_the_whole_field(shipped, capsys):
    """Every ball position on the field lies inside the scope of some 2-robot, no-opponent case."""
    assert main(["--library", str(CASES), "cases", "coverage", "--json"]) == 0
    data = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert data["digest"] == shipped.digest and data["step"] == 50.0
    two = data["robots"]["2"]
    assert two["percent"] == 100.0 and two["gaps"] == [] and two["covered"] == two["points"] == 109 * 73
    geo = FieldConfig().field
    cases = [e.case for e in shipped.entries if len(e.case.roles) == 2 and not e.case.problem.opponents]
    regions = Counter(geo.region(c.problem.ball.x, c.problem.ball.y) for c in cases)
    for zone in ("defence", "midfield", "attack"):
        for side in ("left", "centre", "right"):
            assert regions[f"{zone}/{side}"] >= 2, (zone, side, regions)


def test_shipped_plays_include_the_coach_vocabulary(shipped):
    tags = Counter(t for e in shipped.entries if not e.mirrored for t in e.case.tags)
    for tag in ("forward-pass", "back-pass", "wall-pass", "through-ball", "shot", "clearance", "cross"):
        assert tags[tag] >= 2, tag


def test_mirror_twins(shipped):
    for e in shipped.entries:
        if not e.mirrored:
            continue
        base = shipped.get(e.base_id).case
        twin = e.case
        assert twin.id == base.id + "~m" and not twin.mirror
        assert twin.problem.ball.y == -base.problem.ball.y
        for r in base.roles:
            assert twin.problem.teammates[r].theta == -base.problem.teammates[r].theta or (
                abs(base.problem.teammates[r].theta) == 180
            )
        for a, b in zip(twin.solution["tm1"], base.solution["tm1"], strict=True):
            if isinstance(a, Kick):
                assert {a.type, b.type} in ({"forward"}, {"left", "right"})
            if isinstance(a, Shoot):
                assert {a.target, b.target} in ({"center"}, {"left", "right"})
    assert sum(e.mirrored for e in shipped.entries) == sum(e.case.mirror for e in shipped.entries if not e.mirrored)


def test_mirror_swaps_sides_and_is_an_involution():
    import yaml

    case = Case.model_validate(yaml.safe_load(GOOD_CASE)[0])
    twin = mirrored(case)
    assert twin.solution["tm2"][2].target == "right"
    assert twin.solution["tm2"][0].y == -800 and twin.solution["tm2"][0].theta == 30
    back = mirrored(twin)
    assert back.model_copy(update={"id": case.id, "mirror": True}) == case


def test_plus_x_cases_are_turned_round():
    import yaml

    data = yaml.safe_load(GOOD_CASE)[0]
    data["problem"]["defending_goal"] = "+x"
    case = normalised(Case.model_validate(data))
    assert case.problem.defending_goal == "-x"
    assert (case.problem.ball.x, case.problem.ball.y) == (0.0, -300.0)
    assert case.problem.teammates["tm1"].theta == 180
    assert case.solution["tm2"][0].x == -1000 and case.solution["tm2"][0].theta == 150
    assert case.solution["tm2"][2].target == "left"  # as seen by the robot, sides keep


def test_digest_depends_on_content_not_on_files(tmp_path, shipped):
    copy = tmp_path / "lib"
    shutil.copytree(CASES, copy)
    assert load_library([copy]).digest == shipped.digest
    # all cases in one file, in reverse order: the same library
    merged = "\n".join(reversed([p.read_text() for p in sorted(copy.glob("*.yaml"))]))
    single = tmp_path / "one"
    single.mkdir()
    (single / "all.yaml").write_text(merged)
    assert load_library([single]).digest == shipped.digest
    # any content change changes it
    first = sorted(copy.glob("*.yaml"))[0]
    first.write_text(first.read_text().replace("tau_x: 600", "tau_x: 601", 1))
    assert load_library([copy]).digest != shipped.digest
    assert len(shipped.digest) == 64 and library_digest(e.case for e in shipped.entries) == shipped.digest


def test_unknown_id_suggests_close_matches(shipped):
    import pytest

    with pytest.raises(KeyError, match="did you mean mid-centre-give-and-go"):
        shipped.get("mid-centre-give-and-goo")


def test_one_path_loads_as_a_list_of_it_does(shipped):
    """A single path (a string or a Path) is the library under it, not a list of its characters."""
    for one in (str(CASES), CASES):
        lib = load_library(one)
        assert lib.digest == shipped.digest and len(lib) == len(shipped)
