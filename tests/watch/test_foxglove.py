"""Foxglove scenes in MCAP logs (lab.watch.foxglove, lab.watch.logs): decoded with protobuf from the schemas the
log carries, not with the encoder that wrote them."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader

from casecoord.config.field import FieldConfig
from lab.cli.main import main
from lab.sim.game import play
from lab.watch.foxglove import field_segments
from lab.watch.logs import TRIAL_SPAN, analyze, read_log, write_log
from lab.watch.scene import SceneRecorder, scene_json
from tests.support import ROOT
from tests.support.foxglove import read_topics

WARNING = 3  # foxglove.LogLevel






@pytest.fixture(scope="module")
def game(shipped, tmp_path_factory) -> tuple[Path, dict[str, Any], list[dict[str, Any]]]:
    """Two minutes of each mode, with their scenes, in one MCAP log."""
    config = FieldConfig()
    rows: list[dict[str, Any]] = []
    teams = []
    for mode in ("cbr", "implicit"):
        rec = SceneRecorder(mode, mode, [("1", "own"), ("2", "own")], shipped, config)
        play(shipped, config, mode, 2.0, 1, log=lambda m, mode=mode: rows.append({**m, "mode": mode}), scene=rec)
        teams.append(rec.data())
    scene = scene_json("test", config.field, teams)
    path = write_log(tmp_path_factory.mktemp("fox") / "game.mcap", rows, scene)
    return path, scene, rows


def yaw(q: Any) -> float:
    return 2 * math.atan2(q.z, q.w)


def test_topics_are_foxglove_schemas_on_the_rows_clock(game) -> None:
    path, scene, _ = game
    with path.open("rb") as fh:
        summary = make_reader(fh).get_summary()
    by_topic = {c.topic: (c, summary.schemas[c.schema_id]) for c in summary.channels.values()}
    for topic, name in (("/cbr/scene", "foxglove.SceneUpdate"), ("/implicit/scene", "foxglove.SceneUpdate"),
                        ("/scene/field", "foxglove.SceneUpdate"), ("/log", "foxglove.Log"),
                        ("/tf", "foxglove.FrameTransform")):
        channel, schema = by_topic[topic]
        assert (channel.message_encoding, schema.encoding, schema.name) == ("protobuf", "protobuf", name)
    assert by_topic["/executions"][0].message_encoding == "json"
    topics = read_topics(path)
    for team in scene["teams"]:
        times = [ns for ns, _ in topics[f"/{team['name']}/scene"]]
        assert times == sorted(times) and len(times) == len(team["frames"])  # 5 Hz: one per recorded frame
        assert times[-1] / 1e9 == pytest.approx(120.0, abs=0.3)


def test_the_field_is_one_static_entity_with_every_line(game) -> None:
    path, scene, _ = game
    [(_, update)] = read_topics(path)["/scene/field"]
    [field] = update.entities
    assert field.id == "field" and field.frame_id == "field"
    assert field.lifetime.seconds == 0 and field.lifetime.nanos == 0  # forever
    lines = field.lines[0]
    assert len(lines.points) == 2 * len(field_segments(scene["field"]))
    points = {(round(p.x, 3), round(p.y, 3)) for p in lines.points}
    hl, hw = scene["field"]["length"] / 2000, scene["field"]["width"] / 2000
    assert {(hl, hw), (-hl, -hw), (0.0, hw), (0.0, -hw)} <= points  # corners, the halfway line
    assert len(field.lines) == 3  # the lines and both goals


def test_robots_and_ball_are_the_recorders_frames(game) -> None:
    path, scene, _ = game
    topics = read_topics(path)
    for team in scene["teams"]:
        messages = topics[f"/{team['name']}/scene"]
        moved = set()
        for frame, (ns, update) in zip(team["frames"], messages, strict=True):
            assert ns == int(frame[0] * 1e9)
            entities = {e.id: e for e in update.entities}
            for k, robot in enumerate(team["robots"]):
                x, y, th = frame[3 + 3 * k: 6 + 3 * k]
                body = entities[f"robot/{robot['id']}"].cubes[0]
                assert (body.pose.position.x, body.pose.position.y) == pytest.approx((x / 1000, y / 1000))
                assert yaw(body.pose.orientation) == pytest.approx(th, abs=1e-9)
                label = entities[f"robot/{robot['id']}"].texts[0].text
                assert label.split(" · ")[0] == robot["id"]
                moved.add((robot["id"], x, y))
            if frame[1] is not None:
                ball = entities["ball"].spheres[0].pose.position
                assert (ball.x, ball.y) == pytest.approx((frame[1] / 1000, frame[2] / 1000))
            else:
                assert "ball" in {d.id for d in update.deletions}
        assert len(moved) > 20  # the robots move


def test_a_running_case_shows_its_lanes_and_targets(game) -> None:
    path, scene, _ = game
    cbr = scene["teams"][0]
    messages = read_topics(path)["/cbr/scene"]
    ex = next(e for e in cbr["executions"] if e["lanes"] and e["ended"] is not None and e["ended"] - e["t"] > 1)
    during = [u for ns, u in messages if ex["t"] <= ns / 1e9 < ex["ended"]]
    assert during
    for update in during:
        case = next(e for e in update.entities if e.id == "case")
        assert len(case.cylinders) == len(ex["targets"])
        assert len(case.arrows) == len(ex["lanes"]) + len(ex["targets"])
        assert ex["case"] in case.texts[0].text
        targets = {(round(c.pose.position.x * 1000), round(c.pose.position.y * 1000)) for c in case.cylinders}
        assert targets == {(x, y) for x, y, _ in ex["targets"].values()}
        lane = ex["lanes"][0]
        start = case.arrows[0].pose.position
        assert (start.x, start.y) == pytest.approx((lane["from"][0] / 1000, lane["from"][1] / 1000))
        roles = {e.id: e.texts[0].text for e in update.entities if e.id.startswith("robot/")}
        for role, rid in ex["roles"].items():
            assert f" · {role} · " in roles[f"robot/{rid}"]
    idle = [u for ns, u in messages if ns / 1e9 < cbr["executions"][0]["t"]]
    assert idle and all("case" in {d.id for d in u.deletions} for u in idle)
    implicit = read_topics(path)["/implicit/scene"]
    assert not any(e.id == "case" for _, u in implicit for e in u.entities)


def test_aborts_are_warnings_in_the_log_panel(game) -> None:
    path, scene, _ = game
    cbr = scene["teams"][0]
    assert cbr["aborts"], "the game should have an abort"
    logs = read_topics(path)["/log"]
    warnings = {(ns, m.name) for ns, m in logs if m.level == WARNING and "aborted" in m.message}
    for ab in cbr["aborts"]:
        assert (int(ab["t"] * 1e9), f"cbr/{ab['robot']}") in warnings
    transitions = [m for _, m in logs if "->" in m.message]
    assert len(transitions) == sum(len(t["states"]) for t in scene["teams"])


def test_read_log_analyze_and_stats_still_work(game, capsys) -> None:
    path, _, rows = game
    back = read_log(path)
    assert len(back) == len(rows) and all("event" in r for r in back)
    assert analyze(back)["messages"]["sent"] > 0
    assert main(["cases", "stats", str(path)]) == 0
    assert "cbr" in capsys.readouterr().out


def test_game_and_trials_logs_from_the_cli(tmp_path: Path, capsys) -> None:
    log = tmp_path / "game.mcap"
    assert main(["game", "--minutes", "0.5", "--mode", "cbr", "--log", str(log)]) == 0
    assert "with the scene for Foxglove" in capsys.readouterr().out
    topics = read_topics(log)
    assert len(topics["/scene"]) >= 140 and "/cbr/scene" not in topics
    trials = tmp_path / "trials.mcap"
    assert main(["trials", "--n", "3", "--log", str(trials)]) == 0
    topics = read_topics(trials)
    spans = {ns // int(TRIAL_SPAN * 1e9) for ns, _ in topics["/scene"]}
    assert spans == {0, 1, 2}  # each trial's scene in its own span, as its rows
    rows = {r["trial"] for r in read_log(trials)}
    assert rows == {0, 1, 2}
    starts = {k: min(ns for ns, r in topics["/transitions"] if r["trial"] == k) for k in rows}
    for k, first in starts.items():
        scenes = [ns for ns, _ in topics["/scene"] if ns // int(TRIAL_SPAN * 1e9) == k]
        assert min(scenes) <= first  # the scene starts with the trial's rows, not after them


def test_jsonl_logs_leave_the_scene_out(game, tmp_path: Path) -> None:
    _, scene, rows = game
    path = write_log(tmp_path / "game.jsonl", rows, scene)
    assert read_log(path) == rows


def test_the_layout_is_an_importable_foxglove_layout() -> None:
    layout = json.loads((ROOT / "docs/foxglove/casecoord-layout.json").read_text())
    panels = layout["configById"]

    def ids(node: Any) -> list[str]:
        return [node] if isinstance(node, str) else ids(node["first"]) + ids(node["second"])

    assert sorted(ids(layout["layout"])) == sorted(panels)
    kinds = {pid.split("!")[0]: cfg for pid, cfg in panels.items()}
    three = kinds["3D"]
    assert three["followTf"] == "field" and three["cameraState"]["perspective"] is False
    assert three["topics"]["/scene"]["visible"] and three["topics"]["/scene/field"]["visible"]
    assert kinds["Table"]["topicPath"] == "/executions"
    assert kinds["RosOut"]["topicToRender"] == "/log"
    assert all(p["value"].startswith("/transitions") for p in kinds["StateTransitions"]["paths"])
