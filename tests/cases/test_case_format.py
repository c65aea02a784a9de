"""The case file format as a coach meets it: every problem in one run, messages in the coach's words, size
limits before parsing, and the schema in step with the loader."""

import json
import textwrap

import jsonschema
import pytest
import yaml

from casecoord.cases.errors import LibraryError
from casecoord.cases.library import load_library
from casecoord.cases.schema import file_schema
from casecoord.config.field import FieldConfig, LibraryLimits, PlayLimits
from tests.support import GOOD_CASE, ROOT

EXAMPLE = ROOT / "docs" / "examples" / "mistakes.yaml"  # three cases with a coach's mistakes


def errors_of(path, config=None):
    with pytest.raises(LibraryError) as info:
        load_library([path], config)
    return info.value.errors


def located(errors):
    return [(e.line, e.column, e.path, e.message) for e in errors]


def test_every_problem_of_every_case_in_one_run():
    """Type errors (a missing field, a long id, a bad value) do not keep a case's other checks from running."""
    got = located(errors_of(EXAMPLE))
    assert [g[:3] for g in got] == [
        (4, 3, "[0].id"),
        (4, 3, "[0].description"),
        (7, 5, "[0].problem.ball"),
        (16, 16, "[0].solution.tm1[1].pass.to"),
        (23, 3, "[1].tags"),
        (24, 3, "[1].roles"),
        (29, 27, "[1].problem.teammates.tm2.theta"),
        (35, 19, "[1].solution.tm1[1].dribble.to"),
        (38, 9, "[1].solution.tm2[0].go_to"),
        (41, 3, "[2].scope"),
        (49, 3, "[2].scop"),
        (55, 9, "[2].solution.tm1[2].wait"),
        (56, 9, "[2].solution.tm1[3].pass"),
        (59, 9, "[2].solution.tm2[1].kick"),
    ], "\n".join(map(str, got))
    messages = [g[3] for g in got]
    assert messages[0] == "an id has at most 40 characters, this one has 53"
    assert messages[1].startswith("required field is missing: a sentence saying what the play does")
    assert messages[2] == "the ball (1500, 1900) is outside the field (|x| <= 2700, |y| <= 1800)"
    assert messages[3] == "role tm3 does not exist in this case"
    assert messages[5] == "a case has 1 to 4 roles (tm1..tm4), got 5"
    assert messages[7] == "write the point as [x, y]: to: [600, -600]"
    assert messages[8].startswith("go_to target (3000, 0) is outside the field")
    assert "is 'scop' a misspelling of it?" in messages[9]
    assert messages[10].startswith("unknown field 'scop'; did you mean 'scope'?")
    # the checks that read a whole case ran on the third although its scope is missing
    assert "after 1.5 s of waiting before it" in messages[11]
    assert messages[12].startswith("pass to tm2 is 3225 mm long")
    assert "sends the ball towards our own goal" in messages[13]


def test_invalid_parts_skip_only_the_checks_that_read_them(write):
    # the ball is not a number: the joint actions are still checked, positions of the others too
    text = GOOD_CASE.replace("{x: 0, y: 300}", "{x: zero, y: 300}").replace(
        "      - receive: {from: tm1}\n", "").replace("{x: 1000, y: 800, theta: -30}", "{x: 3000, y: 800}")
    assert {e.path for e in errors_of(write(text))} == {
        "[0].problem.ball.x", "[0].solution.tm1[1].pass", "[0].solution.tm2[0].go_to"}
    # one bad action: the other actions' own checks run, the joint actions wait for it
    text = GOOD_CASE.replace("shoot: {target: left}", "shoot: {target: top}").replace("pass: {to: tm2}",
                                                                                      "pass: {to: tm1}")
    assert located(errors_of(write(text))) == [
        (14, 16, "[0].solution.tm1[1].pass.to", "tm1 cannot pass to/from itself"),
        (18, 17, "[0].solution.tm2[2].shoot.target",
         "'top' is not a shot target; write one of: center, left, right"),
    ]
    # an opponent of the wrong shape: the lanes are not checked against the others, everything else is
    text = GOOD_CASE.replace("    teammates:\n", "    opponents: [{x: 500, y: 600}, {x: 1, z: 2}]\n    teammates:\n")
    text = text.replace("{x: 1000, y: 800, theta: -30}", "{x: 2600, y: -1700, theta: -30}")
    paths = [e.path for e in errors_of(write(text))]
    assert paths == ["[0].problem.opponents[1].y", "[0].problem.opponents[1].z", "[0].scope.opponents",
                     "[0].solution.tm1[1].pass"]


def test_roles_that_are_not_valid_are_taken_from_the_solution(write):
    text = GOOD_CASE.replace("  roles: [tm1, tm2]\n", "").replace("{x: 1000, y: 800, theta: -30}",
                                                                   "{x: 2600, y: -1700, theta: -30}")
    assert [e.path for e in errors_of(write(text))] == ["[0].roles", "[0].solution.tm1[1].pass"]


def test_a_duplicate_id_is_found_even_in_a_case_with_errors(write):
    bad = GOOD_CASE.replace("tau_x: 500", "tau_x: -5")
    errors = errors_of(write(bad + GOOD_CASE.replace("- id:", "- id:", 1)))
    assert [(e.path, e.line) for e in errors] == [("[0].scope.ball.tau_x", 10), ("[1].id", 19)]
    assert "duplicate case id 'demo-pass', first defined at" in errors[1].message


# --- messages ---------------------------------------------------------------------------------------------

MESSAGES = [
    # (old, new, path, message)
    ("roles: [tm1, tm2]", "roles: [tm1, tm2, tm3, tm4, tm1]", "[0].roles", "a case has 1 to 4 roles (tm1..tm4), got 5"),
    ("roles: [tm1, tm2]", "roles: []", "[0].roles", "a case has 1 to 4 roles (tm1..tm4), got 0"),
    ("roles: [tm1, tm2]", "roles: tm1", "[0].roles", "expected a list, got the text 'tm1', e.g. roles: [tm1, tm2]"),
    ("- id: demo-pass", "- id: " + "x" * 41, "[0].id", "an id has at most 40 characters, this one has 41"),
    ("- id: demo-pass", "- id: 42", "[0].id", "expected text, got the number 42; put it in quotes to make it text"),
    ("- id: demo-pass", "- id: demo pass!", "[0].id", "'demo pass!' is not a valid case id: use letters, digits, "
     "'_', '.', '-', starting with a letter or digit ('~' is reserved for generated mirrored twins)"),
    ("- id: demo-pass", "- id: demo-pass~m", "[0].id",
     "'demo-pass~m' is not a valid case id: '~' is reserved for generated mirrored twins"),
    ("description: Pass forward and shoot.", "description: ''", "[0].description", "must not be empty"),
    ("description: Pass forward and shoot.", "description:", "[0].description",
     "expected text, got nothing (an empty value)"),
    ("  roles:", "  mirror: maybe\n  roles:", "[0].mirror", "expected true or false, got the text 'maybe'"),
    ("  roles:", "  tags: shot\n  roles:", "[0].tags", "expected a list, got the text 'shot', e.g. tags: [pass, shot]"),
    ("  roles:", "  colour: red\n  roles:", "[0].colour", "unknown field 'colour'; the fields here are: id, "
     "description, roles, problem, scope, solution, tags, mirror, set_play"),
    ("{to: tm2}", "{to: tm2}\n      - dribble: {to: {x: 100, y: 200}}", "[0].solution.tm1[2].dribble.to",
     "write the point as [x, y]: to: [100, 200]"),
    ("{to: tm2}", "{to: tm2}\n      - dribble: {to: [1, 2, 3]}", "[0].solution.tm1[2].dribble.to",
     "a point is [x, y]: two numbers, got 3"),
    ("{to: tm2}", "{to: tm2}\n      - dribble: {to: [1]}", "[0].solution.tm1[2].dribble.to",
     "a point is [x, y]: two numbers, got 1"),
    ("{to: tm2}", "{to: tm2}\n      - dribble: {to: here}", "[0].solution.tm1[2].dribble.to",
     "write the point as [x, y], e.g. dribble: {to: [1200, -400]}; got the text 'here'"),
    ("- get_ball", "- wait: {seconds: 45}\n      - get_ball", "[0].solution.tm1[0].wait.seconds",
     "must be more than 0 and at most 30 s, got 45"),
    ("- get_ball", "- wait: {until: later}\n      - get_ball", "[0].solution.tm1[0].wait.until",
     "'later' is not a wait condition; write one of: ball_moving"),
    ("- get_ball", "- wait\n      - get_ball", "[0].solution.tm1[0]",
     "wait needs parameters: write wait: {seconds: 1} or wait: {until: ball_moving}"),
    ("shoot: {target: left}", "kick: {type: up}", "[0].solution.tm2[2].kick.type",
     "'up' is not a kick type; write one of: forward, left, right"),
    ("shoot: {target: left}", "shoot: {target: centre}", "[0].solution.tm2[2].shoot.target",
     "'centre' is not a shot target; did you mean 'center'? write one of: center, left, right"),
    ("pass: {to: tm2}", "pass:", "[0].solution.tm1[1].pass.to",
     "pass needs 'to', the role that receives the pass: write pass: {to: tm2}"),
    ("pass: {to: tm2}", "pass: tm2", "[0].solution.tm1[1]",
     "the parameters of pass are a mapping: write pass: {to: tm2}"),
    ("pass: {to: tm2}", "pass", "[0].solution.tm1[1]", "pass needs parameters: write pass: {to: tm2}"),
    ("pass: {to: tm2}", "pas: {to: tm2}", "[0].solution.tm1[1]", "unknown action 'pas'; did you mean pass? the "
     "actions are: go_to, get_ball, kick, pass, receive, shoot, dribble, wait"),
    ("pass: {to: tm2}", "pass: {to: tm2, power: 3}", "[0].solution.tm1[1].pass.power",
     "pass has no parameter 'power'; its parameters are: to"),
    ("pass: {to: tm2}", "pass: {to: TM2}", "[0].solution.tm1[1].pass.to",
     "'TM2' is not a role; roles are tm1, tm2, tm3, tm4 (did you mean tm2?)"),
    ("receive: {from: tm1}", "receive: {form: tm1}", "[0].solution.tm2[1].receive.form",
     "receive has no parameter 'form'; did you mean 'from'? its parameters are: from"),
    ("- get_ball", "- get_ball: {fast: true}", "[0].solution.tm1[0].get_ball.fast",
     "get_ball has no parameter 'fast'; it has no parameters"),
    ("- get_ball", "- {get_ball: , kick: }", "[0].solution.tm1[0]", "an action is a one-key mapping from the action "
     "name to its parameters, e.g. 'pass: {to: tm2}'; this one has 2 keys: write each action as its own list item "
     "('- ...')"),
    ("theta: -30}", "theta: 400}", "[0].solution.tm2[0].go_to.theta", "must be from -360 to 360 degrees, got 400"),
    ("{x: 1000, y: 800,", "{x: .inf, y: 800,", "[0].solution.tm2[0].go_to.x",
     "expected a finite number in mm, got inf"),
    ("{x: 1000, y: 800,", "{x: yes, y: 800,", "[0].solution.tm2[0].go_to.x",
     "expected a number in mm, got true (a yes/no value)"),
    ("{x: 1000, y: 800,", "{x: '1000', y: 800,", "[0].solution.tm2[0].go_to.x",
     "expected a number in mm, got the text '1000' (write it without quotes)"),
    ("tau_x: 500", "tau_x: 500mm", "[0].scope.ball.tau_x",
     "expected a number in mm, got the text '500mm' (write the number without its unit)"),
    ("tau_x: 500", "tau_x: -1", "[0].scope.ball.tau_x", "must be more than 0 mm, got -1"),
    ("    tm2:\n      - go_to", "    striker:\n      - go_to", "[0].solution.striker",
     "'striker' is not a role; roles are tm1, tm2, tm3, tm4"),
    ("    tm1:\n      - get_ball\n      - pass: {to: tm2}\n", "    tm1: []\n", "[0].solution.tm1",
     "every role needs at least one action; this role has none"),
    ("ball: {x: 0, y: 300}", "ball: [0, 300]", "[0].problem.ball", "write it as a mapping: {x: 0, y: 300}"),
    ("ball: {x: 0, y: 300}", "ball: {x: 0, y: 300}\n    defending_goal: x", "[0].problem.defending_goal",
     "'x' is not a goal; did you mean '-x'? write one of: -x, +x"),
    ("ball: {x: 0, y: 300}", "ball: {x: 0, y: 300}\n    opponents: [{x: 0, y: 0}, {x: 0, y: 0}, {x: 0, y: 0}, "
     "{x: 0, y: 0}, {x: 0, y: 0}]", "[0].problem.opponents", "a case has at most 4 opponents, got 5"),
    ("tm1: {x: -200, y: 300, theta: 0}", "tm1: {x: -200, theta: 0}", "[0].problem.teammates.tm1.y",
     "required field is missing: the position across the field in mm (+y to the left when attacking)"),
    ("tm1: {x: -200, y: 300, theta: 0}", "tm1: {x: -200, y: 300, heading: 0}",
     "[0].problem.teammates.tm1.heading",
     "unknown field 'heading'; did you mean 'theta'? the fields here are: x, y, theta"),
    ("    ball: {tau_x: 500, tau_y: 400}", "    ball: 500", "[0].scope.ball",
     "expected a mapping, got the number 500, e.g. ball: {tau_x: 500, tau_y: 400}"),
]


@pytest.mark.parametrize(("old", "new", "path", "message"), MESSAGES, ids=[m[1][:40] for m in MESSAGES])
def test_messages_in_the_coachs_words(write, old, new, path, message):
    assert old in GOOD_CASE
    errors = errors_of(write(GOOD_CASE.replace(old, new, 1)))
    assert (path, message) in [(e.path, e.message) for e in errors], [str(e) for e in errors]


def test_no_message_is_pydantics_own(write):
    """Every default phrase of pydantic that a coach could meet is rewritten."""
    pydantic_words = ("Input should", "Field required", "Extra inputs", "should have at", "String should",
                      "valid dictionary", "Value error", "after validation", "[key]")
    for old, new, _, _ in MESSAGES:
        for e in errors_of(write(GOOD_CASE.replace(old, new, 1))):
            assert not any(w in str(e) for w in pydantic_words), str(e)


@pytest.mark.parametrize(("bare", "loaded"), [("kick", "kick forward"), ("shoot", "shoot center"),
                                               ("kick:", "kick forward")])
def test_actions_with_defaults_may_be_bare_words(write, bare, loaded):
    from casecoord.cases.model import describe_action

    lib = load_library([write(GOOD_CASE.replace("- shoot: {target: left}", f"- {bare}"))])
    assert describe_action(lib.get("demo-pass").case.solution["tm2"][-1]) == loaded


# --- the holding rule -------------------------------------------------------------------------------------


def holding(*waits):
    lines = "".join(f"      - wait: {{seconds: {w}}}\n" for w in waits)
    return GOOD_CASE.replace("      - get_ball\n", "      - get_ball\n" + lines)


def test_the_holding_rule_says_the_rule_it_enforces(write):
    err, = errors_of(write(holding(2.5)))
    assert err.path == "[0].solution.tm1[1].wait"
    assert err.message == (
        "tm1 holds the ball through this wait of 2.5 s; a robot holding the ball may wait at most 2 s in all "
        "([plays] hold_wait_max), so that it plays the ball within the rules' holding limit ([grab] hold_limit)")
    err, = errors_of(write(holding(1.5, 1)))  # waits add up while the robot holds the ball
    assert err.path == "[0].solution.tm1[2].wait" and "(after 1.5 s of waiting before it)" in err.message
    assert load_library([write(holding(1, 1))])
    relaxed = FieldConfig(plays=PlayLimits(hold_wait_max=2.5))
    assert load_library([write(holding(2.5))], relaxed)


def test_hold_wait_max_must_leave_time_before_the_holding_limit(tmp_path):
    from casecoord.config.base import ConfigError
    from casecoord.config.field import load_field_config

    path = tmp_path / "field.toml"
    path.write_text("[plays]\nhold_wait_max = 3.0\n")
    with pytest.raises(ConfigError, match=r"plays.hold_wait_max \(3 s\) must be less than grab.hold_limit \(3 s\)"):
        load_field_config(path)


# --- size limits ------------------------------------------------------------------------------------------


def small(max_file_bytes=1_048_576, max_values=200_000):
    return FieldConfig(library=LibraryLimits(max_file_bytes=max_file_bytes, max_values=max_values))


def test_a_folder_of_more_case_files_than_the_limit_is_refused_without_reading_them(tmp_path):
    import yaml as pyyaml

    case = pyyaml.safe_load(GOOD_CASE)[0]
    for k in range(3):
        (tmp_path / "deep" / str(k)).mkdir(parents=True)
        (tmp_path / "deep" / str(k) / "c.yaml").write_text(pyyaml.safe_dump([{**case, "id": f"c{k}"}]))
    (tmp_path / "deep" / "notes.txt").write_text("not a case file")
    limited = FieldConfig(library=LibraryLimits(max_files=2))
    err, = errors_of(tmp_path / "deep", limited)
    assert (err.file, err.path) == (str(tmp_path / "deep"), "(directory)")
    assert err.message.startswith("more than 2 case files (*.yaml, *.yml) under it, the limit for a library folder "
                                  "([library] max_files in field.toml)")
    assert len(load_library([tmp_path / "deep"], FieldConfig(library=LibraryLimits(max_files=3))).files) == 3


def test_a_file_over_the_byte_limit_is_refused_by_its_size(write, tmp_path):
    path = write(GOOD_CASE)
    size = path.stat().st_size
    err, = errors_of(path, small(max_file_bytes=size - 1))
    assert (err.line, err.column, err.path) == (1, 1, "(file)")
    assert err.message == (
        f"the file has {size:,} bytes, more than the limit of {size - 1:,} bytes for a case file ([library] "
        "max_file_bytes in field.toml): split it into several files, or raise the limit")
    assert load_library([path], small(max_file_bytes=size))
    # a sparse file of 64 MB of zero bytes: refused by its size, never read (its bytes are no YAML)
    huge = tmp_path / "huge.yaml"
    with huge.open("wb") as fh:
        fh.truncate(64 * 2**20)
    err, = errors_of(huge)
    assert "the file has 67,108,864 bytes, more than the limit of 1,048,576 bytes" in err.message


def test_values_are_counted_while_parsing(write):
    three = GOOD_CASE + GOOD_CASE.replace("demo-pass", "b") + GOOD_CASE.replace("demo-pass", "c")
    # the file is refused at the value that crosses the limit: the broken YAML after it is never parsed
    err, = errors_of(write(three + "- [unclosed\n"), small(max_values=100))
    assert err.path == "(file)" and err.line < 30
    assert err.message == (
        "too many values: the file holds more than 100 values, the limit ([library] max_values in field.toml, "
        "aliases counted as what they stand for): split the file, or raise the limit")
    assert len(load_library([write(three)], small(max_values=len(three)))) == 6


def test_the_shipped_config_states_the_limits():
    from casecoord.config.field import load_field_config
    from tests.support import CONFIG

    shipped = load_field_config(CONFIG / "field.toml")
    assert shipped.library == LibraryLimits() and shipped.plays.hold_wait_max == 2.0


# --- YAML features -----------------------------------------------------------------------------------------


def test_anchors_aliases_and_merge_keys(write):
    text = GOOD_CASE + textwrap.dedent("""\
        - id: demo-pass-2
          description: The same start, the receiver deeper.
          roles: [tm1, tm2]
          problem: &start
            ball: {x: 0, y: 300}
            teammates:
              tm1: {x: -200, y: 300, theta: 0}
              tm2: {x: 900, y: 900, theta: 180}
          scope: {ball: &scope {tau_x: 500, tau_y: 400}}
          solution:
            tm1: [get_ball, {pass: {to: tm2}}]
            tm2: [{go_to: {<<: &spot {x: 1200, y: 800}, theta: -30}}, {receive: {from: tm1}}, shoot]
        - id: demo-pass-3
          description: The same start, a bad merge.
          roles: [tm1, tm2]
          problem: *start
          scope: {ball: {<<: *scope, tau_y: -1}}
          solution:
            tm1: [get_ball, {pass: {to: tm2}}]
            tm2: [{go_to: {<<: *spot, theta: -30}}, {receive: {from: tm1}}, shoot]
        """)
    err, = errors_of(write(text))
    assert (err.line, err.column, err.path) == (35, 30, "[2].scope.ball.tau_y")
    lib = load_library([write(text.replace("tau_y: -1", "tau_y: 300"))])
    assert lib.get("demo-pass-2").case.solution["tm2"][0].x == 1200
    assert lib.get("demo-pass-3").case.scope.ball.tau_x == 500


def test_a_file_that_is_not_utf8_names_the_place(tmp_path):
    path = tmp_path / "latin1.yaml"
    path.write_bytes(GOOD_CASE.replace("Pass forward", "Passe en avant, très").encode("latin-1"))
    err, = errors_of(path)
    assert (err.line, err.column, err.path) == (2, 34, "(file)")
    assert err.message == "not UTF-8 text: the byte 0xe8 cannot be read (save the file as UTF-8)"


def test_tags_and_a_second_document_are_refused(write):
    err, = errors_of(write(GOOD_CASE.replace("{x: 0, y: 300}", "!!python/object:os.system {x: 0, y: 300}")))
    assert err.path == "(yaml)" and "not allowed in a case file" in err.message
    err, = errors_of(write(GOOD_CASE + "---\n" + GOOD_CASE))
    assert (err.line, err.path) == (19, "(yaml)") and "a second YAML document" in err.message


@pytest.mark.parametrize(("old", "new", "line", "hint"), [
    ("description: Pass forward and shoot.", "description: Pass: then shoot.", 2, "put the value in quotes"),
    ("  roles: [tm1, tm2]", "\troles: [tm1, tm2]", 3, "indent with spaces"),
    ("description: Pass forward and shoot.", "description: 'Pass forward", 2, "a quote that is not closed"),
])
def test_yaml_syntax_errors_say_what_usually_causes_them(write, old, new, line, hint):
    err, = errors_of(write(GOOD_CASE.replace(old, new, 1)))
    assert (err.path, err.line) == ("(yaml)", line) and hint in err.message, str(err)


# --- the schema follows the loader ------------------------------------------------------------------------


def test_the_schema_refuses_what_the_loader_refuses_for_its_type():
    validator = jsonschema.Draft202012Validator(file_schema())
    for old, new, _, _ in MESSAGES:
        if ".inf" in new:  # JSON has no infinity: only the loader can refuse it
            continue
        assert not validator.is_valid(yaml.safe_load(GOOD_CASE.replace(old, new, 1))), new
    for bare in ("kick", "shoot", "kick:"):
        assert validator.is_valid(yaml.safe_load(GOOD_CASE.replace("- shoot: {target: left}", f"- {bare}")))
    assert json.dumps(file_schema())  # plain JSON


def test_the_documented_report_is_what_the_loader_says(capsys, monkeypatch):
    from lab.cli.main import main

    doc = (ROOT / "docs" / "case-format.md").read_text()
    block = doc.split("$ casecoord cases validate docs/examples/mistakes.yaml\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(ROOT)
    assert main(["cases", "validate", "docs/examples/mistakes.yaml"]) == 1
    assert capsys.readouterr().err == block


def _paths(node, path=()):
    yield path
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, (*path, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, (*path, i))


WRONG = [None, "x", 7, -1e9, True, [], [1, 2], {}, {"x": 1}, "tm9"]


def test_any_wrong_value_anywhere_gets_a_located_message_in_words(tmp_path):
    """Every value of a good case replaced by each of a set of wrong ones: the loader answers with located
    errors in its own words (or loads the case, when the value happens to be valid), and never fails otherwise."""
    import copy

    good = yaml.safe_load(GOOD_CASE)
    pydantic_words = ("Input should", "Field required", "Extra inputs", "should have at", "String should",
                      "valid dictionary", "Value error", "after validation", "[key]")
    path = tmp_path / "case.yaml"
    for where in list(_paths(good))[1:]:
        for wrong in WRONG:
            data = copy.deepcopy(good)
            node = data
            for part in where[:-1]:
                node = node[part]
            node[where[-1]] = wrong
            path.write_text(yaml.safe_dump(data, sort_keys=False))
            try:
                load_library([path])
            except LibraryError as exc:
                for e in exc.errors:
                    assert e.line >= 1 and e.column >= 1 and e.path, str(e)
                    assert not any(w in e.message for w in pydantic_words), (where, wrong, str(e))
