"""A small scene to the format of lab/watch/scene.py's scene_json, made by hand: two teams (one with cases, the implicit
one without), opponents, a ball that is unknown for a while, every list of the format and a detail string that
tries to close the page's script."""

from __future__ import annotations

import math
from typing import Any

from casecoord.config.field import FieldGeometry

HOSTILE = "robot lost the ball </script><script>window.hacked=1</script><!-- & \u2028"


def _frames(seconds: float, every: float, robots: int, unknown: tuple[float, float]) -> list[list[Any]]:
    out: list[list[Any]] = []
    for i in range(int(seconds / every) + 1):
        t = round(i * every, 3)
        bx, by = 1500 * math.sin(t / 7), 900 * math.sin(t / 5)
        row: list[Any] = [t, None, None] if unknown[0] <= t < unknown[1] else [t, round(bx), round(by)]
        for k in range(robots):
            a = t / 9 + k * 1.7
            row += [round(bx - 400 * math.cos(a)), round(by - 400 * math.sin(a)), round(a % (2 * math.pi) - math.pi, 2)]
        out.append(row)
    return out


def _cbr(seconds: float) -> dict[str, Any]:
    executions, states, barriers, aborts = [], [], [], []
    states.append([0.0, "c", "INIT", "SEARCH", "started"])
    t, n = 2.0, 0
    while t + 8 < seconds:
        n += 1
        ok = n % 3 != 0
        ready, go, ended = t + 2.0, t + 2.6, t + (6.0 if ok else 4.0)
        case = "pass-right~m" if n % 2 else "mid-centre-give-and-go"
        execu: dict[str, Any] = {
            "exec": n, "case": case, "t": t, "ended": ended, "outcome": "success" if ok else "timeout",
            "origin": "1", "detail": "" if ok else HOSTILE, "roles": {"tm1": "1", "tm2": "2"},
            "targets": {"1": [-300.0 + 50 * n, 200.0, 0.3], "2": [900.0, -600.0 + 20 * n, 2.8]},
            "lanes": [{"robot": "1", "role": "tm1", "kind": "pass", "from": [-300, 200], "to": [900, -600]},
                      {"robot": "2", "role": "tm2", "kind": "shoot", "from": [900, -600], "to": [2700, 0]},
                      {"robot": "2", "role": "tm2", "kind": "dribble", "from": [900, -600], "to": [1400, -500]}],
            "ready": ready, "go": go if ok else None}
        executions.append(execu)
        states += [[t, "c", "SEARCH", "RETRIEVE", "ball seen"], [t + 0.1, "c", "RETRIEVE", "SEND_INFO", case],
                   [t + 0.2, "c", "SEND_INFO", "WAIT_SYNC", "sent"]]
        for r in ("1", "2"):
            states += [[t + 0.2, r, "WAIT_INFO", "ADAPT", "case"], [t + 0.4, r, "ADAPT", "WAIT_AT_POS", "adapted"]]
        barriers.append([ready, n, "READY", "1"])
        if ok:
            barriers += [[ready + 0.3, n, "READY", "2"], [go, n, "GO", "c"]]
            states.append([go, "c", "WAIT_SYNC", "EXECUTE", "all ready"])
            for r in ("1", "2"):
                states += [[go, r, "WAIT_AT_POS", "EXECUTE", "go"], [ended - 0.5, r, "EXECUTE", "WAIT_END", "done"],
                           [ended, r, "WAIT_END", "WAIT_INFO", "end"]]
            states.append([ended, "c", "EXECUTE", "SEARCH", "success"])
        else:
            aborts.append({"t": ended, "robot": "2", "exec": n, "case": case, "reason": "timeout", "detail": HOSTILE})
            for r in ("1", "2"):
                states.append([ended, r, "WAIT_AT_POS", "WAIT_INFO", "abort: timeout"])
            states.append([ended, "c", "WAIT_SYNC", "SEARCH", "timeout"])
        t = ended + 3.0
    states.sort(key=lambda s: s[0])
    kicks = [{"t": 5.0 + 4 * i, "robot": "1" if i % 2 else "2", "type": "pass" if i % 2 else "shoot",
              "from": [100 * i, 50], "to": [100 * i + 900, -300] if i % 4 else None,
              "class": ["pass", "to_goal", "free", None][i % 4], "until": 6.0 + 4 * i if i % 4 != 3 else None}
             for i in range(int(seconds / 4) - 2)]
    events = [{"t": 11.0, "kind": "out", "robots": ["2"], "why": "ball over the side line"},
              {"t": 11.5, "kind": "reset", "robots": [], "why": "throw-in"},
              {"t": 30.0, "kind": "goal", "robots": ["2"], "why": "shot by 2"}]
    return {"name": "cbr", "label": "case-based + implicit", "summary": {"minutes": seconds / 60, "kicks to pass": 3},
            "robots": [{"id": "1", "side": "own"}, {"id": "2", "side": "own"}, {"id": "o1", "side": "opponent"}],
            "every": 0.2, "frames": _frames(seconds, 0.2, 3, (14.0, 16.0)), "states": states,
            "executions": executions, "barriers": barriers, "aborts": aborts, "kicks": kicks, "events": events}


def synthetic_scene(seconds: float = 60.0) -> dict[str, Any]:
    """Two teams: "cbr" with cases (every third one aborts with HOSTILE as detail) and "implicit" with none."""
    implicit = {"name": "implicit", "label": "implicit behaviours alone", "summary": {"minutes": seconds / 60},
                "robots": [{"id": "1", "side": "own"}, {"id": "2", "side": "own"}, {"id": "o1", "side": "opponent"}],
                "every": 0.2, "frames": _frames(seconds, 0.2, 3, (0.0, 1.0)), "states": [], "executions": [],
                "barriers": [], "aborts": [],
                "kicks": [{"t": 3.0, "robot": "1", "type": "kick", "from": [0, 0], "to": None, "class": None,
                           "until": None}],
                "events": []}
    return {"format": "casecoord.scene/1", "title": "synthetic: 1 minute <b>bold</b>",
            "field": FieldGeometry().model_dump(),
            "colours": {"pass": "#fff176", "to_goal": "#ff5252", "free": "#b0bec5"},
            "classes": {"pass": "kick to pass", "to_goal": "kick to goal", "free": "free ball"},
            "teams": [_cbr(seconds), implicit]}
