"""The deployment files (deploy/systemd, deploy/compose, config/hosts) agree with the code: every command they
run parses with the daemons' own argument parsers, and every config file it names exists and validates.

A daemon's ``main(argv)`` runs for real (argument parsing, ``load_or_exit`` on the config, the daemon's
constructor, which checks e.g. that the robot id is in the team) with the module's ``run`` replaced, so nothing
joins Zenoh. Paths of the target machine are mapped back to this repository: ``/etc/casecoord`` to a copy laid
out as deploy/systemd/README.md installs it, and a container's ``/app`` (the Dockerfile's ``COPY . /app``) and
its volumes to the files they come from.
"""

from __future__ import annotations

import fnmatch
import hashlib
import importlib
import json
import re
import shlex
import shutil
import subprocess
import tomllib
from collections.abc import Callable
from pathlib import Path, PurePosixPath
from typing import Any

import pytest
import yaml

import casecoord.net.node
from casecoord.config.network import BusConfig
from casecoord.config.teamfile import TeamFile
from casecoord.net.bus import zenoh_config
from casecoord.net.team import Team, TeamError, load_team
from lab.cli.main import build_parser
from tests.support import ROOT

SYSTEMD = ROOT / "deploy" / "systemd"
COMPOSE = ROOT / "deploy" / "compose"
HOSTS = ROOT / "config" / "hosts"
UNITS = sorted(SYSTEMD.glob("*.service"))
ETC_CONFIG = "/etc/casecoord/team.toml"  # what every unit reads
VENV_BIN = "/opt/casecoord/.venv/bin/"  # where deploy/systemd/README.md installs the console scripts
SCRIPTS: dict[str, str] = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
ENDPOINT = re.compile(r"^tcp/[A-Za-z0-9_.-]+:\d{1,5}$")
SPAN = re.compile(r"`((?:casecoord|robotd|retrieverd|fieldsim) [^`]+)`")  # a command in a README

ConfigMap = Callable[[str], Path]


# --- checking one command line ----------------------------------------------------------------------------


def check_endpoints(endpoints: tuple[str, ...] | list[str], mode: str, what: str) -> None:
    assert endpoints, f"{what}: no endpoints"
    for e in endpoints:
        assert ENDPOINT.match(e), f"{what}: {e!r} is not tcp/<host>:<port>"
    kind = "listen" if mode == "router" else "connect"
    zenoh_config(BusConfig(mode=mode, **{kind: tuple(endpoints)}))  # Zenoh's own check of the endpoint syntax


_loaded: dict[tuple[Path, bytes], Team] = {}


def cached_load_team(path: str | Path) -> Team:
    """load_team, once per file and content (the configs it names do not change during the tests)."""
    p = Path(path).resolve()
    key = (p, p.read_bytes() if p.is_file() else b"")
    if key not in _loaded:
        _loaded[key] = load_team(p)
    return _loaded[key]


def load(path: Path, what: str) -> Team:
    try:
        return cached_load_team(path)
    except TeamError as exc:
        pytest.fail(f"{what}: {path} does not validate:\n{exc}")


def check_command(argv: list[str], config_map: ConfigMap, monkeypatch: pytest.MonkeyPatch, what: str) -> Any:
    """Parse ``argv`` with the real parser of its program and load the config it names (through
    ``config_map``); return the daemon object (or the parsed casecoord arguments). Fails the test otherwise."""
    prog = PurePosixPath(argv[0]).name
    if prog not in SCRIPTS:
        pytest.fail(f"{what}: {argv[0]!r} is not a console script of the project ({sorted(SCRIPTS)})")
    args = list(argv[1:])
    if prog == "casecoord":
        try:
            ns = build_parser().parse_args(args)
        except SystemExit as exc:
            pytest.fail(f"{what}: casecoord rejects {args} (exit {exc.code})")
        if ns.command == "router":
            check_endpoints(ns.listen or [], "router", what)
        elif ns.command == "up":
            load(config_map(ns.config), what)
        else:
            pytest.fail(f"{what}: casecoord {ns.command} is not a deployment command (router, up)")
        return ns
    if "--config" not in args:  # the default, config/team.toml, is relative to the working directory
        pytest.fail(f"{what}: {prog} without --config")
    for i, a in enumerate(args[:-1]):
        if a == "--config":
            args[i + 1] = str(config_map(args[i + 1]))
    # a daemon's console script is its program (robotd/__main__.py: OpenSSL left out, then the daemon's main), which
    # must not run in the tests' own process
    entry = SCRIPTS[prog].split(":")[0]
    module = importlib.import_module(entry.removesuffix(".__main__") + ".daemon" if entry.endswith(".__main__")
                                     else entry)
    started: list[Any] = []

    def fake_run(main: Callable[..., Any], reload: Any = None) -> int:
        started.append(main.__self__)
        return 0

    monkeypatch.setattr(module, "run", fake_run)
    monkeypatch.setattr(casecoord.net.node, "load_team", cached_load_team)
    try:
        rc = module.main(args)
    except SystemExit as exc:
        pytest.fail(f"{what}: {prog} {args} exits with {exc.code!r} before starting")
    assert rc == 0 and len(started) == 1, f"{what}: {prog} did not start its daemon"
    return started[0]


def readme_commands(readme: Path) -> list[list[str]]:
    return [shlex.split(m) for m in SPAN.findall(readme.read_text())]


# --- systemd ----------------------------------------------------------------------------------------------


def parse_unit(path: Path) -> dict[str, list[tuple[str, str]]]:
    """A unit file's sections as lists of (key, value), in order (keys may repeat), continuation lines joined."""
    sections: dict[str, list[tuple[str, str]]] = {}
    current: list[tuple[str, str]] | None = None
    pending = ""
    for raw in path.read_text().splitlines():
        line = raw.strip()
        if not pending and (not line or line[0] in "#;"):
            continue
        line = pending + line
        if line.endswith("\\"):
            pending = line[:-1] + " "
            continue
        pending = ""
        if line.startswith("[") and line.endswith("]"):
            current = sections.setdefault(line[1:-1], [])
            continue
        key, sep, value = line.partition("=")
        assert sep and current is not None, f"{path.name}: not a unit file line: {raw!r}"
        current.append((key.strip(), value.strip()))
    return sections


def values(unit: dict[str, list[tuple[str, str]]], section: str, key: str) -> list[str]:
    return [v for k, v in unit.get(section, []) if k == key]


def words(unit: dict[str, list[tuple[str, str]]], section: str, key: str) -> set[str]:
    return {w for v in values(unit, section, key) for w in v.split()}


def specifiers(s: str, instance: str | None) -> str:
    """Expand the systemd specifiers the test supports (%i, %%); any other fails."""

    def one(m: re.Match[str]) -> str:
        c = m.group(1)
        if c == "%":
            return "%"
        if c == "i" and instance is not None:
            return instance
        pytest.fail(f"specifier %{c} in {s!r} (not supported here, or not in a template)")

    return re.sub(r"%(.)", one, s)


@pytest.fixture(scope="module")
def etc(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """/etc/casecoord as deploy/systemd/install.sh installs it (--router 127.0.0.1; make deploy-test runs the
    script itself, under systemd)."""
    script = (SYSTEMD / "install.sh").read_text()
    for step in ('"$src/deploy/systemd/team.toml" > /etc/casecoord/team.toml',
                 '"$src/config/field.toml" "$src/config/retrieval.toml" /etc/casecoord/',
                 'cp -rT "$src/cases" /etc/casecoord/cases'):
        assert step in script, f"deploy/systemd/install.sh no longer installs: {step}"
    d = tmp_path_factory.mktemp("etc") / "casecoord"
    d.mkdir()
    placeholder = 'connect = ["tcp/192.168.1.10:7447"]'
    template = (SYSTEMD / "team.toml").read_text()
    assert placeholder in template, "the template's [bus] connect is the placeholder install.sh replaces"
    (d / "team.toml").write_text(template.replace(placeholder, 'connect = ["tcp/127.0.0.1:7447"]'))
    shutil.copy(ROOT / "config" / "field.toml", d)
    shutil.copy(ROOT / "config" / "retrieval.toml", d)
    shutil.copytree(ROOT / "cases", d / "cases")
    return d


def etc_map(etc: Path) -> ConfigMap:
    def mapped(p: str) -> Path:
        if p != ETC_CONFIG:
            pytest.fail(f"config {p!r}: the units read {ETC_CONFIG} (deploy/systemd/README.md)")
        return etc / "team.toml"

    return mapped


def test_units_exist() -> None:
    names = {p.name for p in UNITS}
    assert {"robotd@.service", "retrieverd@.service", "fieldsim.service", "casecoord-router.service"} <= names


def test_installed_config_validates(etc: Path) -> None:
    team = load(etc / "team.toml", "deploy/systemd/team.toml installed in /etc/casecoord")
    check_endpoints(team.file.bus.connect, team.file.bus.mode, "deploy/systemd/team.toml [bus] connect")
    assert team.file.bus.mode == "client"


@pytest.mark.parametrize("path", UNITS, ids=[p.name for p in UNITS])
def test_unit(path: Path, etc: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    unit = parse_unit(path)
    assert set(unit) == {"Unit", "Service", "Install"}, f"{path.name}: sections {sorted(unit)}"
    service = dict(unit["Service"])
    for key, want in (("User", "casecoord"), ("Restart", "on-failure"), ("KillSignal", "SIGTERM"),
                      ("TimeoutStopSec", "10"), ("NoNewPrivileges", "true"), ("ProtectSystem", "strict"),
                      ("PrivateTmp", "true")):
        assert service.get(key) == want, f"{path.name}: {key}={service.get(key)!r}, want {want}"
    assert float(service["RestartSec"]) > 0
    assert "network-online.target" in words(unit, "Unit", "After") & words(unit, "Unit", "Wants")
    assert values(unit, "Install", "WantedBy") == ["multi-user.target"]
    for key in ("Requires", "Requisite", "BindsTo", "PartOf"):  # the router may be on another host
        assert "casecoord-router.service" not in words(unit, "Unit", key), f"{path.name}: {key}= the router"

    (exec_start,) = values(unit, "Service", "ExecStart")
    argv0 = shlex.split(exec_start.lstrip("-@:+!"))
    assert argv0[0].startswith(VENV_BIN), f"{path.name}: {argv0[0]} is not in {VENV_BIN}"
    template = path.name.endswith("@.service")
    team = load(etc / "team.toml", "the installed config")
    retriever = argv0[0].endswith("/retrieverd")
    instances = (list(team.file.team.candidates) if retriever else list(team.file.team.robots)) if template else [None]
    for instance in instances:
        argv = [specifiers(a, instance) for a in argv0]
        what = f"{path.name} ({instance})" if template else path.name
        started = check_command(argv, etc_map(etc), monkeypatch, what)
        if argv0[0].endswith("/robotd"):
            assert started.rid == instance, f"{what}: runs robot {started.rid}, not the instance"
        if retriever:
            assert started.me == instance, f"{what}: coordinates from robot {started.me}, not the instance"
    if "--config" in argv0:  # a daemon of the team: after the router when it runs here too
        assert "casecoord-router.service" in words(unit, "Unit", "After"), f"{path.name}: not After= the router"
    if template:
        assert "%i" in exec_start, f"{path.name}: a template that ignores its instance"


def test_systemd_readme(etc: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    readme = (SYSTEMD / "README.md").read_text()
    assert ETC_CONFIG in readme and VENV_BIN.rstrip("/") in readme
    team = load(etc / "team.toml", "the installed config")
    enabled = [w for line in re.findall(r"systemctl enable --now ([^\n`)]+)", readme) for w in line.split()]
    assert enabled, "deploy/systemd/README.md enables no unit"
    for name in enabled:
        base, at, instance = name.partition("@")
        unit = SYSTEMD / (f"{base}@.service" if at else f"{name.removesuffix('.service')}.service")
        assert unit.exists(), f"README enables {name}: no {unit.name}"
        if at:
            assert instance in team.file.team.robots, f"README enables {name}: not a robot of the config"
    for argv in readme_commands(SYSTEMD / "README.md"):
        for rid in team.file.team.robots if "%i" in argv else [None]:
            check_command([specifiers(a, rid) for a in argv], etc_map(etc), monkeypatch, f"README: {argv}")


def test_systemd_analyze_verify(tmp_path: Path) -> None:
    exe = shutil.which("systemd-analyze")
    if exe is None:
        pytest.skip("no systemd-analyze")
    copies = []
    for p in UNITS:
        copies.append(tmp_path / p.name.replace("@.", "@1."))
        shutil.copy(p, copies[-1])
    out = subprocess.run([exe, "verify", "--man=no", *map(str, copies)], capture_output=True, text=True,
                         timeout=30)
    problems = [line for line in (out.stdout + out.stderr).splitlines()
                if line.strip() and "is not executable" not in line]  # /opt/casecoord is not installed here
    assert not problems, "\n".join(problems)


# --- docker compose ---------------------------------------------------------------------------------------


def compose() -> dict[str, Any]:
    """The compose file as docker compose reads it with none of its variables set: ``${NAME:-default}`` is the
    default."""
    text = re.sub(r"\$\{[A-Z_]+:-([^}]*)\}", r"\1", (COMPOSE / "docker-compose.yml").read_text())
    return yaml.safe_load(text)


def spl_compose() -> dict[str, Any]:
    """docker-compose.yml with its 7-robot override spl.yml, merged as docker compose merges them: a service of
    both takes the override's keys, its volumes merged by their target; a new service runs the same image as
    robot1 (built by the base file)."""
    base = compose()
    over = yaml.safe_load((COMPOSE / "spl.yml").read_text())
    services = {}
    for name, s in over["services"].items():
        merged = {**base["services"].get(name, base["services"]["robot1"]), **s}
        if name in base["services"]:
            volumes = {v.split(":")[1]: v for v in base["services"][name].get("volumes", [])}
            volumes.update({v.split(":")[1]: v for v in s.get("volumes", [])})
            merged["volumes"] = list(volumes.values())
        services[name] = merged
    return {**base, "services": {**base["services"], **services}}


def dockerfile() -> list[list[str]]:
    """The Dockerfile's instructions, split into words (continuation lines joined)."""
    text = re.sub(r"\\\n", " ", (COMPOSE / "Dockerfile").read_text())
    return [line.split(None, 1) for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")]


def dockerignored(rel: PurePosixPath) -> bool:
    patterns = [p.strip() for p in (ROOT / ".dockerignore").read_text().splitlines()
                if p.strip() and not p.startswith("#")]
    prefixes = ["/".join(rel.parts[: i + 1]) for i in range(len(rel.parts))]
    return any(fnmatch.fnmatchcase(x, p) or fnmatch.fnmatchcase(x, p.removeprefix("**/")) or
               fnmatch.fnmatchcase(PurePosixPath(x).name, p.removeprefix("**/"))
               for x in prefixes for p in patterns)


def container_map(service: dict[str, Any]) -> Callable[[str], Path]:
    """A path inside the service's container -> the file of this repository it is."""
    context = (COMPOSE / service["build"]["context"]).resolve()
    copies = [ins[1].split() for ins in dockerfile() if ins[0].upper() == "COPY"]
    assert [".", "/app"] in copies, "the Dockerfile does not COPY . /app"
    mounts: dict[PurePosixPath, Path] = {}
    for v in service.get("volumes", []):
        source, target, *_ = v.split(":")
        assert source.startswith("."), f"volume {v}: not a file of this repository"
        mounts[PurePosixPath(target)] = COMPOSE / source

    def mapped(p: str) -> Path:
        q = PurePosixPath(p)
        assert q.is_absolute(), f"{p}: relative to the container's working directory"
        for target, source in mounts.items():
            if q == target or target in q.parents:
                return source / q.relative_to(target)
        if PurePosixPath("/app") in q.parents:
            rel = q.relative_to("/app")
            assert not dockerignored(rel), f"{p}: excluded from the image by .dockerignore"
            return context / rel
        pytest.fail(f"{p}: neither in the image's /app nor a volume")

    return mapped


def compose_config_map(service: dict[str, Any], tmp: Path) -> ConfigMap:
    """The team config a service names: its [paths] (container paths) must exist in the container; returns a
    copy with them mapped to this repository, for load_team."""
    to_host = container_map(service)

    def mapped(p: str) -> Path:
        host = to_host(p)
        assert host.is_file(), f"{p} ({host}) does not exist"
        text = host.read_text()
        tf = TeamFile.model_validate(tomllib.loads(text))
        for entry in (tf.paths.field, tf.paths.retrieval, *tf.paths.cases):
            inside = entry if entry.startswith("/") else str(PurePosixPath(p).parent / entry)
            target = to_host(inside)
            assert target.exists(), f"{p}: [paths] {entry} ({target}) does not exist"
            quoted = json.dumps(entry)
            assert quoted in text, f"{p}: write [paths] {entry} as a basic string"
            text = text.replace(quoted, json.dumps(str(target)))
        copy = tmp / f"{PurePosixPath(p).stem}.{hashlib.sha256(text.encode()).hexdigest()[:16]}.toml"
        if not copy.exists():
            copy.write_text(text)
        return copy

    return mapped


SERVICES = sorted(compose()["services"])


@pytest.fixture(scope="module")
def scratch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Where the compose team configs with [paths] mapped to this repository go (one file per content)."""
    return tmp_path_factory.mktemp("compose")


def test_compose_layout() -> None:
    c = compose()
    assert {"router", "fieldsim", "retriever1", "retriever2", "robot1", "robot2"} <= set(c["services"])
    for name, s in c["services"].items():
        context = (COMPOSE / s["build"]["context"]).resolve()
        assert context == ROOT, f"{name}: build context {context}, not the repository root"
        assert (context / s["build"]["dockerfile"]).resolve() == COMPOSE / "Dockerfile", name
        assert "command" in s, f"{name}: no command"
        if name != "router":
            assert s["depends_on"]["router"]["condition"] == "service_healthy", name
        assert s["network_mode"] == "host", f"{name}: not on the host's network (dockerd runs without a bridge)"
    ins = dockerfile()
    assert ins[0] == ["ARG", "BASE=python:3.11-slim"], "the base image is a build argument, python:3.11-slim"
    assert all(i[1].split()[0] == "${BASE}" for i in ins if i[0] == "FROM")
    assert any(ins[0] == "RUN" and "pip install -r requirements.lock" in ins[1] and "pip install --no-deps ." in ins[1]
               for ins in dockerfile())  # the locked versions, then casecoord itself


@pytest.mark.parametrize("spl", [False, True], ids=["compose", "spl"])
def test_compose_team(scratch: Path, spl: bool) -> None:
    """The compose team: clients of the router service (on the host's loopback, as every container uses the
    host's network), which listens on the endpoint they connect to, and every robot of the team (and the
    retriever, and the field) has its container. With the override spl.yml: seven robots, every container
    mounting team-spl.toml."""
    c = spl_compose() if spl else compose()
    services = c["services"]
    if spl:
        for name, s in services.items():
            assert s["volumes"] == ["./team-spl.toml:/app/deploy/compose/team.toml:ro"], name
    router = build_parser().parse_args(services["router"]["command"][1:])
    listening = {e.removeprefix("tcp/") for e in router.listen}
    team = load(compose_config_map(services["robot1"], scratch)("/app/deploy/compose/team.toml"), "compose team")
    assert team.file.bus.mode == "client"
    check_endpoints(team.file.bus.connect, "client", "deploy/compose/team.toml [bus] connect")
    for e in team.file.bus.connect:
        assert e.removeprefix("tcp/") in listening, f"connect {e}: not the router service's endpoint"
    argvs = [s["command"] if isinstance(s["command"], list) else shlex.split(s["command"]) for s in services.values()]
    robots = [a[a.index("--robot") + 1] for a in argvs if a[0] == "robotd"]
    assert sorted(robots) == sorted(team.file.team.robots), f"robot containers {robots}"
    candidates = [a[a.index("--robot") + 1] for a in argvs if a[0] == "retrieverd"]
    assert candidates == list(team.file.team.candidates), f"coordinator containers {candidates}"
    assert len(candidates) > 1, "the compose team has a standby coordinator"
    assert [a[0] for a in argvs].count("fieldsim") == 1
    if spl:
        assert len(team.file.team.robots) == 7 and team.file.team.goalkeeper == "5"


@pytest.mark.parametrize("name", SERVICES + [f"spl:{n}" for n in sorted(spl_compose()["services"])])
def test_compose_command(name: str, scratch: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    service = spl_compose()["services"][name[4:]] if name.startswith("spl:") else compose()["services"][name]
    cmd = service["command"]
    argv = cmd if isinstance(cmd, list) else shlex.split(cmd)
    check_command(argv, compose_config_map(service, scratch), monkeypatch, f"compose service {name}")


def test_dockerfile_cmd(scratch: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (cmd,) = [ins[1] for ins in dockerfile() if ins[0].upper() == "CMD"]
    service = compose()["services"]["router"]
    check_command(json.loads(cmd), compose_config_map(service, scratch), monkeypatch, "Dockerfile CMD")


def test_compose_readme(scratch: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    readme = COMPOSE / "README.md"
    assert "docker compose -f deploy/compose/docker-compose.yml up --build" in readme.read_text()
    service = compose()["services"]["robot1"]
    commands = readme_commands(readme)
    assert commands
    for argv in commands:
        check_command(argv, compose_config_map(service, scratch), monkeypatch, f"compose README: {argv}")


# --- config/hosts -----------------------------------------------------------------------------------------


def test_hosts_config() -> None:
    team = load(HOSTS / "team.toml", "config/hosts/team.toml")
    assert team.file.bus.mode == "client" and not team.file.bus.multicast_scouting
    check_endpoints(team.file.bus.connect, "client", "config/hosts/team.toml [bus] connect")
    assert all("127.0.0.1" not in e and "localhost" not in e for e in team.file.bus.connect)


def test_hosts_readme(monkeypatch: pytest.MonkeyPatch) -> None:
    """The README's commands (run from the repository root; N: each robot id) parse and load their config."""
    team = load(HOSTS / "team.toml", "config/hosts/team.toml")
    commands = readme_commands(HOSTS / "README.md")
    assert {a[0] for a in commands} >= {"casecoord", "robotd", "retrieverd", "fieldsim"}

    def from_root(p: str) -> Path:
        assert not Path(p).is_absolute(), p
        return ROOT / p

    for argv in commands:
        for rid in team.file.team.robots if "N" in argv else [None]:
            check_command([rid if a == "N" else a for a in argv], from_root, monkeypatch, f"hosts README: {argv}")


# --- the checker itself can fail --------------------------------------------------------------------------


@pytest.mark.parametrize("argv", [
    ["robotd", "--config", "config/team.toml", "--robto", "1"],  # a typo'd flag
    ["robotd", "--config", "config/team.toml", "--robot", "9"],  # not a robot of the team
    ["robotd", "--config", "config/nope.toml", "--robot", "1"],  # no such config
    ["robotd", "--robot", "1"],  # no --config
    ["retrieverd", "--config", "config/team.toml", "--log-format", "xml"],
    ["fieldsim", "--config", "config/team.toml", "--lockstep", "--realtime"],
    ["fieldsim", "--config", "config/team.toml", "--speed", "0"],
    ["casecoord", "router", "--listen", "tcp/0.0.0.0"],
    ["casecoord", "up", "--config", "config/team.toml", "--no-routr"],
    ["casecoordd", "router"],
])
def test_checker_rejects(argv: list[str], monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises((pytest.fail.Exception, AssertionError)):
        check_command(argv, lambda p: ROOT / p, monkeypatch, "bad")


def test_checker_rejects_invalid_config(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    bad = tmp_path / "team.toml"
    bad.write_text((ROOT / "config" / "team.toml").read_text().replace('"1"]', '"1", "c"]'))
    with pytest.raises(pytest.fail.Exception):
        check_command(["retrieverd", "--config", "team.toml"], lambda p: tmp_path / p, monkeypatch, "bad")


def test_the_deploy_driver_refuses_a_wrong_command(capsys: pytest.CaptureFixture[str]) -> None:
    """`python -m lab.ops.deploy` (make wheelhouse, make deploy-test): a usage error is exit 2 with a message; the
    real run is `make deploy-test`, which `.ci/run` calls after `make test`."""
    from lab.ops.deploy import main

    with pytest.raises(SystemExit) as info:
        main(["deploy"])
    assert info.value.code == 2 and "invalid choice: 'deploy'" in capsys.readouterr().err
    assert "make deploy-test" in (ROOT / ".ci" / "run").read_text()
