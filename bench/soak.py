"""A competition day in lockstep: a 2-robot team over the real daemons for ``--hours`` simulated hours (default
24: one fieldsim game of ``--hours`` x 60 minutes), with robot and coordinator restarts sprinkled in.

* Faults, at seeded random simulated times (``--faults-per-hour``, default 3, the kind drawn for each): a
  ``robot_restart`` SIGKILLs a robotd that is not on the retriever robot and starts it again with the same
  command; a ``coordinator_restart`` SIGKILLs the active coordinator and starts it again. With two coordinator
  candidates (``--candidates``, the default) the one that leads is asked at fault time (:func:`active_coordinator`),
  so the other takes over: each coordinator restart is a failover. The daemons are clients of a router in this
  process, as the deploy files run a team.
* Samples, once per simulated hour (fieldsim's clock, ``casecoord/<team>/clock``), for every daemon process, from
  /proc: resident memory (VmRSS), threads, open file descriptors and, of these, sockets: the Zenoh links and
  listeners it holds (the daemons open no other socket). Beside them, the daemons' liveliness tokens the lab's
  router holds (one per daemon when none is missing or left over).
* Per daemon: the memory growth after the first hour, as the least-squares slope over the hourly samples from
  hour 1 on and as their max - min; fds, threads, sockets at hour 1 and at the end. Target: slope <= 1 MB per
  simulated hour, and fds, threads, sockets not growing: the median of the later half of the samples from hour
  1 on no higher than the median of the earlier half (a sample caught amid a restart's short-lived threads is
  not growth). A restarted daemon's series spans its incarnations (the table counts its restarts): its growth
  says how a fresh daemon that joins a game under way settles; robotd.1 and fieldsim live the whole day.

Prints a table and, with ``--json``, one JSON object of the figures as the last line. Not part of ``make bench``
(a day takes about 50 minutes here); ``--quick`` is two simulated hours.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import random
import signal
import statistics
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path

from casecoord.config.args import MAX_MINUTES, integer
from casecoord.config.network import protocol_settings
from casecoord.net.bus import Keys
from casecoord.net.team import load_team
from lab.launch.processes import Processes, unix_endpoint
from lab.launch.router import Router
from lab.launch.teamfile import LabTeam, daemon_commands, write_team

ROOT = Path(__file__).resolve().parent.parent

HOUR = 3600.0
FAULT_KINDS = ("robot_restart", "coordinator_restart")
SLOPE_TARGET = 1.0  # MB per simulated hour
FIRST_FAULT = 60.0  # s: no fault in the first simulated minute (the team is still settling in)


def fault_schedule(hours: int, per_hour: int, seed: int) -> list[tuple[float, str]]:
    """``per_hour`` faults in every simulated hour at seeded random times, each of a random kind; sorted."""
    rng = random.Random(seed)
    out = []
    for h in range(hours):
        lo, hi = max(h * HOUR, FIRST_FAULT), min((h + 1) * HOUR, hours * HOUR - FIRST_FAULT)
        out += [(rng.uniform(lo, hi), rng.choice(FAULT_KINDS)) for _ in range(per_hour if hi > lo else 0)]
    return sorted(out)


def active_coordinator(procs: Processes, leading: str | None = None) -> str | None:
    """The coordinator process to kill: the one of candidate ``leading`` (the robot whose retrieverd says it
    leads), else the first retrieverd running (``retrieverd``, or ``retrieverd.<id>`` in the candidates' order)."""
    names = [n for n in procs.procs if n == "retrieverd" or n.startswith("retrieverd.")]
    running = [n for n in names if procs.procs[n].poll() is None]
    if leading is not None and f"retrieverd.{leading}" in running:
        return f"retrieverd.{leading}"
    return running[0] if running else None


def fault_target(kind: str, procs: Processes, robots: tuple[str, ...], rng: random.Random,
                 leading: str | None = None) -> str | None:
    """The process a fault hits, looked up when it strikes (None: nobody to hit)."""
    if kind == "coordinator_restart":
        return active_coordinator(procs, leading)
    mates = [f"robotd.{r}" for r in robots[1:]]  # robotd.1 runs on the retriever robot: it lives the whole day
    return rng.choice(mates) if mates else None


def slope(ys: list[float]) -> float:
    """The least-squares slope of ``ys`` over 0, 1, 2, ... (0 for fewer than two)."""
    n = len(ys)
    if n < 2:
        return 0.0
    mx, my = (n - 1) / 2, sum(ys) / n
    return sum((x - mx) * (y - my) for x, y in enumerate(ys)) / sum((x - mx) ** 2 for x in range(n))


def judge(samples: list[dict[str, dict[str, float]]], restarts: Counter) -> dict[str, dict]:
    """Per daemon: its hourly series (samples[h]: at simulated hour h), the growth from hour 1 on, and whether it
    stays within the target."""
    out = {}
    names = sorted({n for s in samples for n in s})
    for name in names:
        series = {k: [s[name][k] if name in s else None for s in samples] for k in ("rss_mb", "fds", "threads",
                                                                                   "sockets")}
        rss = [v for v in series["rss_mb"][1:] if v is not None]
        later = {k: [v for v in vs[1:] if v is not None] for k, vs in series.items()}
        # a count grows when its later samples sit higher than its earlier ones (medians of the two halves, from
        # hour 1 on): one sample caught during a restart's short-lived threads is not growth, a steady rise is
        growth = {k: (statistics.median(vs[(len(vs) + 1) // 2:]) - statistics.median(vs[:len(vs) // 2]))
                  if len(vs) >= 2 else 0 for k, vs in later.items() if k != "rss_mb"}
        s = slope(rss)
        out[name] = {"rss_mb": series["rss_mb"], "slope_mb_per_h": round(s, 3),
                     "rss_range_mb": round(max(rss) - min(rss), 2) if rss else 0.0,
                     "fds": series["fds"], "threads": series["threads"], "sessions": series["sockets"],
                     "restarts": restarts[name],
                     "ok": s <= SLOPE_TARGET and all(g <= 0 for g in growth.values())}
    return out


def soak(hours: int, seed: int, per_hour: int, logs: Path | None = None,
         say: Callable[[str], None] = print, candidates: int = 2) -> dict:
    """Play the day; the figures (see the module's docstring)."""
    messaging, coord = protocol_settings("reliable")
    schedule = fault_schedule(hours, per_hour, seed)
    rng = random.Random(seed + 1)
    samples: list[dict[str, dict[str, float]]] = []
    peers: list[int] = []
    faults: Counter = Counter()
    restarts: Counter = Counter()
    with tempfile.TemporaryDirectory(prefix="cc-soak-") as tmp:
        base = logs or Path(tmp)
        endpoint = unix_endpoint(Path(tmp))
        robots = ("1", "2")
        coordinators = robots[:candidates] if candidates > 1 else ()
        # clients of a router in this process, as the deploy files run a team: in Zenoh's peer mesh a restarted
        # peer could wedge the session of another (docs/benchmarks.md, "A day of play")
        path = write_team(base / "team", LabTeam(endpoint, peer=False, messaging=messaging, coord=coord, seed=seed,
                          minutes=hours * 60, robots=robots, coordinators=coordinators))
        team = load_team(path)
        cands = team.file.team.candidates
        procs = Processes(base / "logs", pin=team.file.sim.pin, batch=team.file.sim.batch)
        procs.finite.add("fieldsim")
        retrievers = {f"retriever/{c}" for c in cands}
        everyone = {f"robot/{r}" for r in robots} | retrievers | {"fieldsim/field"}
        killed: Counter = Counter()  # the leading candidate each coordinator restart hit (a failover to the other)

        async def run() -> dict:
            async with Router((endpoint,), team.name, mode="router", key=team.key) as router:
                clock = router.bus.subscribe(Keys(team.name).clock)
                t0 = time.perf_counter()
                procs.start(daemon_commands(path, robots, coordinators=coordinators))

                async def leading() -> str | None:
                    """The candidate whose retrieverd says it leads (asked when a coordinator fault strikes)."""
                    if len(cands) < 2:
                        return None
                    with contextlib.suppress(TimeoutError):
                        got = await router.collect(retrievers, 10.0, procs)
                        return next((c for c in cands if got[f"retriever/{c}"].get("leading")), None)
                    return None

                await router.wait_alive(everyone, 60, procs)
                t, due = 0.0, list(schedule)

                def sample() -> None:
                    samples.append(procs.usage())
                    peers.append(len(router.alive))
                    rss = " ".join(f"{n} {u['rss_mb']:.1f}" for n, u in sorted(samples[-1].items()))
                    say(f"  hour {len(samples) - 1:>2} (t={t:8.0f} s, wall {time.perf_counter() - t0:6.0f} s): "
                        f"RSS MB {rss}; faults {sum(faults.values())}")

                sample()
                while True:
                    try:
                        final = await router.wait_final(0.2, procs)
                        break
                    except TimeoutError:
                        pass
                    for _, data in clock.drain():
                        try:
                            t = max(t, float(json.loads(data)["t"]))
                        except (ValueError, KeyError, TypeError):
                            continue
                    while due and due[0][0] <= t:
                        _, kind = due.pop(0)
                        lead = await leading() if kind == "coordinator_restart" else None
                        target = fault_target(kind, procs, robots, rng, lead)
                        if lead is not None:
                            killed[lead] += 1
                        if target is not None:
                            procs.kill(target, signal.SIGKILL)
                            procs.restart(target)
                            faults[kind] += 1
                            restarts[target] += 1
                    if t >= len(samples) * HOUR - 1e-6 and len(samples) <= hours:
                        sample()
                if len(samples) <= hours:  # the last hour, sampled before the daemons' final reports
                    t = final["t"]
                    sample()
                want = {f"robot/{r}" for r in robots} | retrievers
                reports = await router.collect(want, 30.0, procs)
                return {"final": final, "reports": reports, "wall_s": time.perf_counter() - t0}

        try:
            got = asyncio.run(run())
        finally:
            codes = procs.stop()
        bad = {n: c for n, c in codes.items() if c != 0}
        if bad:
            raise RuntimeError(f"daemons did not exit cleanly: {procs.explain(codes)}")
    daemons = judge(samples, restarts)
    rets = {c: got["reports"][f"retriever/{c}"] for c in cands}
    kept = {**{f"records.{c}": [len(r["records"]), r["records_total"]] for c, r in rets.items()},  # newest N of M
            **{f"outcomes.{r}": [len(got["reports"][f"robot/{r}"]["outcomes"]),
                                 got["reports"][f"robot/{r}"]["outcomes_total"]] for r in robots}}
    totals: Counter = Counter()
    for r in rets.values():
        totals.update(r.get("totals", {}))
    claims = sum(len(r.get("claims", [])) for r in rets.values())  # of the candidates' current runs
    lab_ok = len(peers) < 2 or peers[-1] <= peers[1]
    return {"hours": hours, "seed": seed, "wall_s": round(got["wall_s"], 1),
            "realtime_factor": round(hours * HOUR / got["wall_s"], 1), "daemons": daemons,
            "faults": {k: faults[k] for k in FAULT_KINDS}, "lab_peers": peers,
            "kicks": got["final"]["kicks"], "kept_at_end": kept, "totals_at_end": dict(totals),
            "candidates": list(cands), "claims_at_end": claims, "leaders_killed": dict(killed),
            "terms_at_end": {c: r.get("term") for c, r in rets.items()},
            "ok": all(d["ok"] for d in daemons.values()) and lab_ok}


def table(r: dict) -> str:
    lines = [f"{r['hours']:g} simulated hours in {r['wall_s']:.0f} s wall ({r['realtime_factor']:.0f}x real time), "
             f"faults: " + ", ".join(f"{k} {v}" for k, v in r["faults"].items()),
             f"{'daemon':<12} {'restarts':>8} {'RSS h1':>8} {'RSS end':>8} {'slope':>10} {'max-min':>8} "
             f"{'fds':>9} {'threads':>9} {'sockets':>9}  target"]

    def span(vs: list) -> str:
        vs = [v for v in vs[1:] if v is not None]
        return f"{vs[0]:>4}->{vs[-1]:<4}" if vs else "-"

    for name, d in r["daemons"].items():
        rss = [v for v in d["rss_mb"][1:] if v is not None]
        lines.append(f"{name:<12} {d['restarts']:>8} {rss[0] if rss else 0:>8.1f} {rss[-1] if rss else 0:>8.1f} "
                     f"{d['slope_mb_per_h']:>5.2f} MB/h {d['rss_range_mb']:>5.1f} MB {span(d['fds']):>9} "
                     f"{span(d['threads']):>9} {span(d['sessions']):>9}  {'PASS' if d['ok'] else 'FAIL'}")
    lines.append(f"daemons' tokens at the lab's router, hourly: {' '.join(map(str, r['lab_peers']))}")
    if len(r["candidates"]) > 1:
        lines.append(f"coordinator candidates {', '.join(r['candidates'])}: restarts of the leading one, by robot: "
                     + (", ".join(f"{k} {v}" for k, v in sorted(r["leaders_killed"].items())) or "none")
                     + f"; terms at the end {r['terms_at_end']}")
    lines.append("kept at the end (the newest N of M, since the daemon's last start): "
                 + ", ".join(f"{k} {n} of {m}" for k, (n, m) in r["kept_at_end"].items()))
    lines.append(f"target: after hour 1, <= {SLOPE_TARGET:g} MB per simulated hour per daemon, fds, threads, "
                 f"sockets and peers not growing: {'PASS' if r['ok'] else 'FAIL'}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--hours", type=integer("simulated hours", 1, int(MAX_MINUTES // 60)), default=24,
                        help="simulated hours (default 24: one game of that length)")
    parser.add_argument("--quick", action="store_true", help="2 simulated hours (a few minutes)")
    parser.add_argument("--seed", type=integer("a seed", 0), default=1)
    parser.add_argument("--faults-per-hour", type=integer("faults per simulated hour", 0, 60), default=3)
    parser.add_argument("--candidates", type=integer("coordinator candidates", 1, 2), default=2,
                        help="coordinator candidates (default 2: a coordinator restart is a failover to the other)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    hours = 2 if args.quick else args.hours
    try:
        r = soak(hours, args.seed, args.faults_per_hour, say=lambda line: print(line, flush=True),
                 candidates=args.candidates)
    except (RuntimeError, TimeoutError) as exc:
        print(f"soak: {exc}", file=sys.stderr)
        return 1
    print(table(r))
    if args.json:
        print(json.dumps(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
