"""One malformed file per error kind: the library refuses to load and says file, line, column and field."""

import itertools
import re

import pytest

from casecoord.cases.errors import LibraryError
from casecoord.cases.library import load_library
from tests.support import GOOD_CASE


def errors_of(path_or_paths):
    paths = path_or_paths if isinstance(path_or_paths, list) else [path_or_paths]
    with pytest.raises(LibraryError) as info:
        load_library(paths)
    return info.value.errors


def only(errors):
    assert len(errors) == 1, [str(e) for e in errors]
    return errors[0]


def replace(old, new, text=GOOD_CASE):
    assert old in text
    return text.replace(old, new, 1)


def test_good_case_loads(write):
    lib = load_library([write(GOOD_CASE)])
    assert [e.id for e in lib.entries] == ["demo-pass", "demo-pass~m"]


@pytest.mark.parametrize(
    ("old", "new", "line", "column", "path", "message"),
    [
        # structure (pydantic)
        ("  description: Pass forward and shoot.\n", "", 1, 3, "[0].description", "required field is missing"),
        ("{x: 0, y: 300}", "{x: zero, y: 300}", 5, 12, "[0].problem.ball.x",
         "expected a number in mm, got the text 'zero'"),
        ("tau_x: 500", "tau_x: 0", 10, 12, "[0].scope.ball.tau_x", "must be more than 0 mm, got 0"),
        ("theta: 180}", "theta: 180, speed: 3}", 8, 41, "[0].problem.teammates.tm2.speed", "unknown field 'speed'"),
        ("      - get_ball\n", "      - grab_ball\n", 13, 9, "[0].solution.tm1[0]", "unknown action 'grab_ball'"),
        ("pass: {to: tm2}", "pass: {to: striker}", 14, 16, "[0].solution.tm1[1].pass.to",
         "'striker' is not a role"),
        ("shoot: {target: left}", "shoot: {target: top}", 18, 17, "[0].solution.tm2[2].shoot.target",
         "'top' is not a shot target; write one of: center, left, right"),
        ("- id: demo-pass", "- id: demo~pass", 1, 3, "[0].id", "not a valid case id"),
        # semantics
        ("{x: 0, y: 300}", "{x: 0, y: 2000}", 5, 5, "[0].problem.ball", "outside the field"),
        ("{x: 1000, y: 800, theta: -30}", "{x: 3000, y: 800, theta: -30}", 16, 9,
         "[0].solution.tm2[0].go_to", "go_to target (3000, 800) is outside the field"),
        ("      - receive: {from: tm1}\n", "", 14, 9, "[0].solution.tm1[1].pass",
         "no matching 'receive: {from: tm1}'"),
        ("pass: {to: tm2}", "pass: {to: tm3}", 14, 16, "[0].solution.tm1[1].pass.to", "role tm3 does not exist"),
        ("{x: 1000, y: 800, theta: -30}", "{x: 2600, y: -1700, theta: -30}", 14, 9, "[0].solution.tm1[1].pass",
         "pass to tm2 is 3280 mm long; an AIBO pass kick covers 400..3200 mm"),
        ("      - get_ball\n      - pass: {to: tm2}\n",
         "      - get_ball\n      - go_to: {x: 100, y: 100}\n      - pass: {to: tm2}\n",
         14, 9, "[0].solution.tm1[1].go_to", "walks while holding the ball: use dribble"),
    ],
)
def test_each_error_kind_is_located(write, old, new, line, column, path, message):
    file = write(replace(old, new))
    err = only(errors_of(file))
    assert (err.file, err.line, err.column, err.path) == (str(file), line, column, path), str(err)
    assert message in err.message
    assert str(err).startswith(f"{file}:{line}:{column}: {path}: ")


def test_roles_must_be_numbered_in_order(write):
    errors = errors_of(write(replace("roles: [tm1, tm2]", "roles: [tm1, tm3]")))
    assert (errors[0].line, errors[0].column, errors[0].path) == (3, 3, "[0].roles")
    assert "roles must be tm1, tm2 in this order" in errors[0].message
    assert "[0].solution.tm2" in {e.path for e in errors}  # and every key that no longer fits is named


def test_yaml_syntax_error(write):
    file = write(replace("  scope:\n", "  scope: [\n"))
    err = only(errors_of(file))
    assert err.path == "(yaml)" and err.line >= 10 and err.file == str(file)


def test_duplicate_yaml_key(write):
    file = write(replace("{x: 900, y: 900, theta: 180}", "{x: 900, x: 800, y: 900, theta: 180}"))
    err = only(errors_of(file))
    assert (err.line, err.column, err.path) == (8, 21, "[0].problem.teammates.tm2.x")
    assert "duplicate key 'x' (first at line 8, column 13)" in err.message


def test_joint_actions_out_of_order(write):
    text = GOOD_CASE.replace(
        "      - go_to: {x: 1000, y: 800, theta: -30}\n",
        "      - go_to: {x: 1000, y: 800, theta: -30}\n      - get_ball\n",
    )
    err = only(errors_of(write(text)))
    assert err.path == "[0].solution.tm2[1].get_ball"
    assert "can never happen: the ball is on its way from tm1 to tm2" in err.message


def test_a_kick_towards_our_own_goal_is_refused(write):
    text = replace("{x: 1000, y: 800, theta: -30}", "{x: 1000, y: 800, theta: 170}")
    text = replace("shoot: {target: left}", "kick: {type: forward}", text)
    err = only(errors_of(write(text)))
    assert (err.line, err.column, err.path) == (18, 9, "[0].solution.tm2[2].kick")
    assert "sends the ball towards our own goal (170°)" in err.message
    assert load_library([write(text.replace("theta: 170", "theta: 60"))])  # up-field and to the side is fine


def test_wait_needs_exactly_one_condition(write):
    file = write(replace("      - get_ball\n", "      - wait: {seconds: 1, until: ball_moving}\n      - get_ball\n"))
    err = only(errors_of(file))
    assert err.path == "[0].solution.tm1[0].wait" and "exactly one of 'seconds' or 'until'" in err.message


def test_opponent_scope_count_and_own_lane(write):
    text = replace("    teammates:\n", "    opponents:\n      - {x: 500, y: 600}\n    teammates:\n")
    scope, lane = errors_of(write(text))  # the scopes do not keep the lanes from being checked
    assert scope.path == "[0].scope.opponents" and "0 opponent scopes for 1 opponent in" in scope.message
    assert lane.path == "[0].solution.tm1[1].pass" and "blocked by this case's own opponent 0" in lane.message
    text = text.replace("    ball: {tau_x: 500, tau_y: 400}\n",
                        "    ball: {tau_x: 500, tau_y: 400}\n    opponents:\n      - {tau_x: 300, tau_y: 300}\n")
    err = only(errors_of(write(text)))
    assert err.path == "[0].solution.tm1[1].pass" and "blocked by this case's own opponent 0" in err.message


def test_symmetric_case_with_mirror_is_refused(write):
    text = """\
    id: solo
    description: Shoot.
    roles: [tm1]
    problem:
      ball: {x: 1500, y: 0}
      teammates: {tm1: {x: 1300, y: 0}}
    scope: {ball: {tau_x: 500, tau_y: 500}}
    solution: {tm1: [get_ball, {shoot: {target: center}}]}
    """
    err = only(errors_of(write(text)))
    assert (err.line, err.column, err.path) == (1, 1, "mirror") and "set 'mirror: false'" in err.message
    assert load_library([write(text + "mirror: false\n")]).entries[0].id == "solo"


def test_every_error_is_reported_not_just_the_first(write):
    text = replace("tau_x: 500", "tau_x: -1")
    text = replace("pass: {to: tm2}", "pass: {to: tm9}", text)
    text = replace("  description: Pass forward and shoot.\n", "", text)
    errors = errors_of(write(text))
    assert {e.path for e in errors} == {"[0].scope.ball.tau_x", "[0].solution.tm1[1].pass.to", "[0].description"}
    # semantic errors are reported together too
    text = replace("{x: 0, y: 300}", "{x: 0, y: 2000}")
    text = replace("{x: 1000, y: 800, theta: -30}", "{x: 3000, y: 800, theta: -30}", text)
    paths = {e.path for e in errors_of(write(text))}
    assert {"[0].problem.ball", "[0].solution.tm2[0].go_to"} <= paths


def test_duplicate_ids_across_files_name_both(write):
    a = write(GOOD_CASE, "a.yaml")
    b = write("# another file\n" + GOOD_CASE, "b.yaml")
    err = only(errors_of([a, b]))
    assert err.file == str(b) and (err.line, err.column, err.path) == (2, 3, "[0].id")
    assert f"first defined at {a}:1" in err.message


def test_a_file_named_twice_is_read_once(write, tmp_path):
    path = write(GOOD_CASE)
    assert len(load_library([path, tmp_path, path])) == 2


def test_a_bad_file_means_no_library_at_all(write):
    good = write(GOOD_CASE.replace("demo-pass", "other"), "good.yaml")
    bad = write(replace("tau_x: 500", "tau_x: 0"), "bad.yaml")
    errors = errors_of([good, bad])
    assert [e.file for e in errors] == [str(bad)]


@pytest.mark.parametrize(
    ("text", "message"),
    [("", "got an empty file"), ("42\n", "got the number 42"), ("- 1\n", "[0]: a case is a mapping with id")],
)
def test_not_a_case_file(write, text, message):
    errors = errors_of(write(text))
    assert any(message in str(e) for e in errors), [str(e) for e in errors]


def test_hostile_yaml_is_refused_quickly(write):
    levels = "abcdefghi"
    laughs = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [{', '.join(['*' + p] * 9)}]\n" for p, c in itertools.pairwise(levels))
    err = only(errors_of(write(laughs)))
    assert (err.line, err.column, err.path) == (6, 12, "(file)")
    assert err.message.startswith("too many values: the alias *e stands for 66,430 values and brings the file to "
                                  "more than 200,000, the limit ([library] max_values in field.toml")
    err = only(errors_of(write("[" * 5000 + "]" * 5000)))
    assert err.path == "(yaml)" and "nested more than 32 levels deep" in err.message
    err = only(errors_of(write("&a [*a]\n")))
    assert err.path == "(yaml)"


def test_missing_path_and_empty_directory(tmp_path):
    err = only(errors_of(tmp_path / "nope.yaml"))
    assert "no such file" in err.message
    err = only(errors_of(tmp_path))
    assert "no case files" in err.message


def test_report_format(write):
    file = write(replace("tau_x: 500", "tau_x: 0"))
    with pytest.raises(LibraryError) as info:
        load_library([file])
    lines = info.value.report().splitlines()
    assert lines[0] == "invalid case library: 1 error(s) in 1 file(s)"
    assert re.fullmatch(rf"{re.escape(str(file))}:10:12: \[0\]\.scope\.ball\.tau_x: .+", lines[1])
