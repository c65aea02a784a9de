"""The HTML replay (lab/watch/replay.py, lab/watch/replay.html) in a real browser: Debian's chromium driven by
Playwright.

The page is opened from file:// as a person would open it, driven with its keys, buttons and fields, and checked
through what it shows (the info panel's text, a screenshot), against the scene embedded in the same file. Any
console error or page error fails the test. Playwright never downloads a browser here: it runs /usr/bin/chromium
(`make chromium` installs it).
"""

from __future__ import annotations

import io
import json
import math
import os
import re
from collections.abc import Iterator
from decimal import ROUND_HALF_UP, Decimal
from pathlib import Path
from typing import Any

import pytest

from lab.cli.main import main
from lab.watch.replay import write_replay
from lab.watch.scene import Timeline
from tests.support.scene_sample import HOSTILE, synthetic_scene

pytestmark = pytest.mark.browser

CHROMIUM = Path("/usr/bin/chromium")
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
        "--disable-component-update", "--disable-sync"]
VIEW = {"width": 1200, "height": 700}
SCENE = re.compile(r'<script type="application/json" id="scene">(.*?)</script>', re.S)


@pytest.fixture(scope="module")
def browser(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    if not CHROMIUM.exists():
        pytest.fail("install chromium: make chromium")
    from playwright.sync_api import sync_playwright

    old = os.environ.get("PLAYWRIGHT_BROWSERS_PATH")
    os.environ["PLAYWRIGHT_BROWSERS_PATH"] = str(tmp_path_factory.mktemp("no-browsers"))
    try:
        with sync_playwright() as pw:
            ctx = pw.chromium.launch_persistent_context(
                str(tmp_path_factory.mktemp("chromium-profile")), executable_path=str(CHROMIUM), args=ARGS,
                viewport=VIEW, offline=True)
            yield ctx
            ctx.close()
    finally:
        if old is None:
            os.environ.pop("PLAYWRIGHT_BROWSERS_PATH", None)
        else:
            os.environ["PLAYWRIGHT_BROWSERS_PATH"] = old


class Page:
    """One replay page, with every console error and page error it raised."""

    def __init__(self, ctx: Any, path: Path) -> None:
        self.errors: list[str] = []
        self.requests: list[str] = []
        self.p = ctx.new_page()
        self.p.on("console", lambda m: self.errors.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
        self.p.on("pageerror", lambda e: self.errors.append(f"page error: {e}"))
        self.p.on("request", lambda r: self.requests.append(r.url))
        self.p.goto(path.as_uri())
        self.p.wait_for_function("window.replayReady === true", timeout=20_000)

    def text(self, sel: str) -> str:
        return str(self.p.inner_text(sel)).strip()

    def goto(self, t: float) -> None:
        self.p.fill("#goto", repr(t))
        self.p.press("#goto", "Enter")

    def key(self, key: str) -> None:
        self.p.locator("body").press(key)

    def states(self) -> dict[str, list[str]]:
        rows = self.p.locator("#states tbody tr")
        out = {}
        for i in range(rows.count()):
            row = rows.nth(i)
            out[str(row.get_attribute("data-robot"))] = [c.strip() for c in row.locator("td").all_inner_texts()]
        return out

    def roles(self) -> list[str]:
        return [x.strip() for x in self.p.locator("#roles li").all_inner_texts()]

    def close(self) -> None:
        self.p.close()
        assert self.errors == []
        assert all(u.startswith("file://") for u in self.requests), self.requests


def embedded(path: Path) -> dict[str, Any]:
    m = SCENE.search(path.read_text())
    assert m, "no scene in the page"
    return json.loads(m[1])


def state_at(team: dict[str, Any], robot: str, t: float) -> str:
    """The robot's state at t from the states table: the last transition at or before t (before the first one,
    the state it left)."""
    mine = [s for s in team["states"] if str(s[1]) == robot]
    done = [s for s in mine if s[0] <= t]
    return str(done[-1][3]) if done else str(mine[0][2]) if mine else ""


def counters_text(team: dict[str, Any], t: float) -> str:
    """What the page's counters say at t, from lab.watch.scene's Timeline (kicks by class once classified, cases)."""
    c = Timeline(team).at(t).counters
    kicks = " · ".join(f"{name} {c.get(name, 0)}" for name in ("kick to pass", "kick to goal", "free ball"))
    return (f"{kicks}\ncases started {c.get('cases started', 0)} · succeeded {c.get('cases succeeded', 0)}"
            f" · aborted {c.get('cases aborted', 0)}")


def seconds(t: float) -> str:
    """How the page writes a time: JavaScript's toFixed(1) (the exact value, halves up), then " s"."""
    return f"{Decimal(t).quantize(Decimal('0.1'), ROUND_HALF_UP)} s"


def js_round(v: float) -> int:
    """JavaScript's Math.round (halves go up)."""
    return math.floor(v + 0.5)


def running(team: dict[str, Any], t: float) -> dict[str, Any] | None:
    started = [e for e in team["executions"] if e["t"] <= t]
    if not started:
        return None
    e = started[-1]
    return e if e["ended"] is None or t <= e["ended"] else None


def check_case_at(page: Page, team: dict[str, Any], t: float) -> dict[str, Any]:
    """Seek to t with the page's time field; it shows the case running then, its roles and every state."""
    page.goto(t)
    assert page.text("#t") == seconds(t)
    e = running(team, t)
    assert e is not None
    assert page.text("#case") == e["case"]
    assert f"exec {e['exec']} " in page.text("#exec")
    assert sorted(page.roles()) == sorted(f"robot {rid} · {role}" for role, rid in e["roles"].items())
    assert page.text("#targets") == "positions: " + " · ".join(
        f"{rid} ({js_round(x)}, {js_round(y)}) {js_round(math.degrees(th))}°"
        for rid, (x, y, th) in e["targets"].items())
    shown = page.states()
    robots = {str(r) for r in e["roles"].values()} | {"c"}
    snap = Timeline(team).at(t)
    assert snap.execution is not None and snap.execution["exec"] == e["exec"]
    for rid in robots:
        assert shown[rid][2] == state_at(team, rid, t), (rid, t)
    for r in snap.robots:
        if r.side == "opponent" and r.id not in shown:
            continue
        assert shown[r.id][2] == r.state and shown[r.id][1] == (r.role or "")
    assert shown["c"][2] == snap.coordinator
    for role, rid in e["roles"].items():
        assert shown[str(rid)][1] == role
    assert page.p.inner_text("#counters").strip() == counters_text(team, t)
    return e


def check_next_abort(page: Page, team: dict[str, Any], t: float) -> dict[str, Any]:
    """From time t, the a key jumps to the next abort; the page shows its robot, reason and detail."""
    a = next(a for a in team["aborts"] if a["t"] > t)
    page.key("a")
    assert page.text("#t") == seconds(a["t"])
    same = [b for b in team["aborts"] if b["t"] == a["t"]]
    shown = page.text("#abort")
    assert any(f"robot {b['robot']}" in shown and f" · {b['reason']}" in shown and b["detail"][:30] in shown
               for b in same), shown
    assert page.p.locator("#abort.recent").count() == 1
    return a


def check_play(page: Page) -> None:
    before = page.text("#t")
    page.key("+")
    assert page.p.input_value("#speed") == "16"
    page.key("Space")
    assert page.text("#play") == "pause"
    page.p.wait_for_function(f"document.getElementById('t').textContent !== {json.dumps(before)}", timeout=10_000)
    page.key("Space")
    assert page.text("#play") == "play"
    assert float(page.text("#t").removesuffix(" s")) > float(before.removesuffix(" s"))


def check_picture(page: Page, out: Path | None = None) -> None:
    """A screenshot of the page has the field's green, an own robot's red, and many colours."""
    from PIL import Image

    png = page.p.screenshot(path=str(out) if out else None)
    img = Image.open(io.BytesIO(png)).convert("RGB")
    colours = img.getcolors(maxcolors=1 << 20) or []
    counts = {c: n for n, c in colours}
    assert len(counts) > 200
    assert counts.get((0x2E, 0x7D, 0x32), 0) > 50_000  # the grass
    assert counts.get((0xD3, 0x2F, 0x2F), 0) > 100  # own robots' bodies


def test_the_page_embeds_the_scene_safely(tmp_path: Path) -> None:
    scene = synthetic_scene(30)
    path = write_replay(scene, tmp_path / "r.html")
    text = path.read_text()
    assert embedded(path) == scene
    assert text.count("</script>") == 2 and "<script>window.hacked" not in text
    assert "<title>synthetic: 1 minute &lt;b&gt;bold&lt;/b&gt;</title>" in text
    assert not re.search(r"""(src|href)=["']?(https?:)?//""", text)


def test_a_synthetic_replay_in_chromium(browser: Any, tmp_path: Path) -> None:
    scene = synthetic_scene(60)
    page = Page(browser, write_replay(scene, tmp_path / "r.html"))
    cbr, implicit = scene["teams"]
    assert page.text("#title") == scene["title"]
    assert page.text("#t") == "0.0 s" and page.text("#case") == "none"
    check_play(page)
    e = cbr["executions"][1]
    check_case_at(page, cbr, e["go"] + 0.1)
    assert "READY: 1, 2 · GO at" in page.text("#barriers")
    check_next_abort(page, cbr, e["go"] + 0.1)
    assert HOSTILE.replace("\u2028", "").split("<")[0].strip() in page.text("#abort")
    assert page.p.evaluate("window.hacked") is None
    page.key("n")
    nxt = next(x for x in cbr["executions"] if x["t"] > cbr["aborts"][0]["t"])
    assert page.text("#case") == nxt["case"] and page.text("#t") == seconds(nxt["t"])
    page.key("N")
    page.key("N")
    assert page.text("#t") == seconds(cbr["executions"][1]["t"])
    t = page.text("#t")
    page.p.select_option("#team", label="implicit")
    assert page.text("#teamlabel") == implicit["label"] and page.text("#t") == t
    assert page.text("#case") == "none" and page.text("#abort") == "none yet"
    page.key("a")
    page.key("n")
    assert page.text("#t") == t
    page.goto(0.5)  # the ball is unknown here
    page.p.check("#show-state")
    page.p.select_option("#team", label="cbr")
    assert page.p.locator("#events .ev", has_text="c: INIT → SEARCH (started)").count() == 1
    page.goto(15.0)  # the ball is unknown from 14 s to 16 s
    page.goto(0.5)
    page.p.locator("#events .ev", has_text="GO (exec 1)").click()
    assert page.text("#t") == seconds(cbr["barriers"][2][0])
    check_picture(page)
    page.close()


@pytest.mark.parametrize("teams", ["none", "bare"])
def test_empty_replays_open_without_errors(browser: Any, tmp_path: Path, teams: str) -> None:
    scene = synthetic_scene(10)
    if teams == "none":
        scene["teams"] = []
    else:
        scene["teams"] = [{"name": "x", "label": "nothing", "robots": [], "frames": [], "states": [],
                           "executions": [], "barriers": [], "aborts": [], "kicks": [], "events": []}]
    page = Page(browser, write_replay(scene, tmp_path / "r.html"))
    for key in ("Space", "n", "N", "a", "A", "ArrowRight", "ArrowLeft"):
        page.key(key)
    assert page.text("#case") == "none"
    page.close()



@pytest.fixture(scope="module")
def game(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("game") / "game.html"
    assert main(["game", "--minutes", "3", "--mode", "both", "--seed", "1",
                 "--replay", str(path)]) == 0
    return path


def test_a_game_replay_in_chromium(browser: Any, game: Path, tmp_path: Path) -> None:
    scene = embedded(game)
    assert [t["name"] for t in scene["teams"]] == ["cbr", "implicit"]
    cbr, implicit = scene["teams"]
    page = Page(browser, game)
    assert page.text("#title") == scene["title"]
    check_play(page)
    # a case that reached its GO: half-way through its execution, and while the robots walk to their positions
    e = next(x for x in cbr["executions"] if x["go"] is not None and x["ended"] is not None and len(x["roles"]) > 1)
    during = round((e["go"] + e["ended"]) / 2, 3)
    check_case_at(page, cbr, during)
    assert "GO at" in page.text("#barriers")
    ready = [b for b in cbr["barriers"] if b[1] == e["exec"] and b[2] == "READY" and b[0] < e["go"]]
    if ready and ready[0][0] > e["t"]:
        check_case_at(page, cbr, ready[0][0])
        assert page.text("#barriers").startswith(f"READY: {ready[0][3]} · no GO yet")
    # the next abort, with its reason and detail; then the case jumps land on executions' starts
    assert cbr["aborts"], "seed 1's 3 minutes have aborts"
    start = during if cbr["aborts"][-1]["t"] > during else 0.0
    page.goto(start)
    a = check_next_abort(page, cbr, start)
    page.key("N")
    before = [x for x in cbr["executions"] if x["t"] < a["t"]][-1]
    assert page.text("#t") == seconds(before["t"]) and page.text("#case") == before["case"]
    page.key("n")
    after = next(x for x in cbr["executions"] if x["t"] > before["t"])
    assert page.text("#t") == seconds(after["t"]) and page.text("#case") == after["case"]
    assert f"exec {after['exec']} " in page.text("#exec")
    # the other team at the same time: no case, no state machines of cases, its own counters
    t = page.text("#t")
    page.p.select_option("#team", label="implicit")
    assert page.text("#t") == t and page.text("#teamlabel") == implicit["label"]
    assert page.text("#case") == "none" and page.roles() == []
    assert page.p.inner_text("#counters").strip() == counters_text(implicit, float(t.removesuffix(" s")))
    check_picture(page)
    page.p.select_option("#team", label="cbr")
    check_case_at(page, cbr, during)
    # with every transition listed, the list holds only the rows in view
    page.p.check("#show-state")
    assert len(cbr["states"]) > 150 and page.p.locator("#events .ev").count() < 60
    now = float(page.p.locator("#events .ev.now .et").inner_text())  # the current row's time
    last = max(s[0] for s in cbr["states"] if s[0] <= during)
    assert round(last, 1) <= now <= round(during, 1)
    check_picture(page, tmp_path / "game.png")
    page.close()


def test_a_trials_replay_in_chromium(browser: Any, tmp_path: Path) -> None:
    path = tmp_path / "trials.html"
    assert main(["trials", "--n", "3", "--replay", str(path)]) == 0
    scene = embedded(path)
    (team,) = scene["teams"]
    runs = [e for e in team["events"] if e["kind"] == "run"]
    assert len(runs) == 3
    page = Page(browser, path)
    assert page.p.locator("#teambox").is_hidden()
    assert page.p.locator("#events .ev.field", has_text=runs[0]["why"]).count() == 1
    page.key("n")
    first = team["executions"][0]
    assert page.text("#case") == first["case"]
    check_case_at(page, team, first["t"] + 0.5 * ((first["ended"] or first["t"] + 1) - first["t"]))
    # each trial numbers its executions from 1 again: the second trial's case shows only its own barriers
    second = team["executions"][1]
    assert second["exec"] == first["exec"]
    ready = sorted(b[0] for b in team["barriers"] if b[0] >= second["t"] and b[1] == second["exec"])
    check_case_at(page, team, (second["t"] + ready[0]) / 2)
    assert page.text("#barriers") == "READY: none yet · no GO yet"
    check_play(page)
    check_picture(page)
    page.close()
