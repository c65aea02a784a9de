"""The command-line validation layer every console script uses (``casecoord``, ``robotd``, ``retrieverd``,
``fieldsim``): typed, range-checked option values whose errors name the option, the value, the unit and the
range, and files checked before any work starts.

* :class:`Parser` is an ``argparse.ArgumentParser`` that reads ``-1e3``, ``-.5`` and ``-inf`` as values (plain
  argparse takes ``-1e3`` for an option), so that they reach their option's check.
* :func:`number`, :func:`integer` and their presets (:data:`PROBABILITY`, :func:`seconds`, :data:`SEED`, ...) are
  ``type=`` callables: NaN, infinities and values out of range are refused (argparse then exits 2 with the
  message). Each keeps its range, so a test can ask what it admits.
* :func:`output_file`, :func:`output_dir`, :func:`input_file`, :func:`input_dir`: paths, checked when parsed;
  an input must exist and be readable, an output must be writable (its missing parent folders may be created).

Exit codes of every console script: 0 success, 1 bad input (an invalid file, an unknown case id), 2 usage (an
unknown option, a value out of range, a missing or unreadable path), 3 the network could not be reached
(daemons, up, router, intrude).
"""

from __future__ import annotations

import argparse
import contextlib
import ipaddress
import math
import os
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

# what ``argparse`` should read as a negative number rather than an option: -1, -1.5, -.5, -1e3, -inf, -nan
_NEGATIVE = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE)


class UsageError(Exception):
    """A command-line value that cannot be used, found after parsing (exit status 2)."""


class Parser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` that takes ``-1e3`` or ``-inf`` as a value; subparsers are Parsers too."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        self._negative_number_matcher = _NEGATIVE


def _fmt(v: float) -> str:
    return f"{v:g}"


@dataclass(frozen=True)
class Number:
    """A finite number in a range; ``unit`` names what it counts ("mm", "seconds", "a probability")."""

    unit: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False  # lo itself is refused
    integer: bool = False

    def __call__(self, text: str) -> float | int:
        try:
            value = int(text, 10) if self.integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {self._what()}") from None
        if not self.admits(value):
            raise argparse.ArgumentTypeError(f"{text!r}: {self.describe()}")
        return value

    def _what(self) -> str:
        return f"a whole number ({self.unit})" if self.integer else f"a number ({self.unit})"

    def admits(self, value: float) -> bool:
        if not math.isfinite(value):
            return False
        if self.lo is not None and (value < self.lo or (self.lo_open and value == self.lo)):
            return False
        return self.hi is None or value <= self.hi

    def describe(self) -> str:
        """The rule in words: "must be a finite number of seconds, > 0 and <= 600"."""
        rng = []
        if self.lo is not None:
            rng.append(f"{'>' if self.lo_open else '>='} {_fmt(self.lo)}")
        if self.hi is not None:
            rng.append(f"<= {_fmt(self.hi)}")
        kind = "a whole number" if self.integer else "a finite number"
        return f"must be {kind} ({self.unit})" + (f", {' and '.join(rng)}" if rng else "")


def number(unit: str, lo: float | None = None, hi: float | None = None, lo_open: bool = False) -> Number:
    return Number(unit, lo, hi, lo_open)


def integer(unit: str, lo: int | None = None, hi: int | None = None) -> Number:
    return Number(unit, lo, hi, integer=True)


def seconds(lo: float = 0.0, hi: float = 3600.0, lo_open: bool = False) -> Number:
    return Number("seconds", lo, hi, lo_open)


MAX_MINUTES = 1440.0  # a day of play: more is surely a typo (a 60-minute game is the paper's experiment)
MINUTES = Number("simulated minutes", 0.0, MAX_MINUTES, lo_open=True)
PROBABILITY = Number("a probability", 0.0, 1.0)
SEED = Number("a seed", 0, 2**63 - 1, integer=True)
SPEED = Number("simulated seconds per wall second", 0.0, 1000.0, lo_open=True)
COORDINATE = Number("mm", -1e5, 1e5)  # checked against the field itself where the field is known
DEGREES = Number("degrees", -3600.0, 3600.0)


def _shown(text: str) -> str:
    return repr(text if len(text) <= 60 else text[:57] + "...")


@dataclass(frozen=True)
class Word:
    """A word of a given form (``pattern``, and ``check`` if given), e.g. a robot id or a team name."""

    what: str  # "a robot id (1 to 6 letters or digits)"
    pattern: str
    check: Callable[[str], bool] | None = field(default=None, compare=False)

    def admits(self, text: str) -> bool:
        return re.fullmatch(self.pattern, text) is not None and (self.check is None or self.check(text))

    def __call__(self, text: str) -> str:
        if not self.admits(text):
            raise argparse.ArgumentTypeError(f"{_shown(text)} is not {self.what}")
        return text


@dataclass(frozen=True)
class Words:
    """A comma-separated list of :class:`Word` s, as a tuple (``1,2,3``)."""

    item: Word
    lo: int = 1
    hi: int = 16

    def __call__(self, text: str) -> tuple[str, ...]:
        items = tuple(w.strip() for w in text.split(","))
        if not self.lo <= len(items) <= self.hi:
            raise argparse.ArgumentTypeError(f"{_shown(text)}: give {self.lo} to {self.hi}, separated by commas")
        for w in items:
            if not self.item.admits(w):
                raise argparse.ArgumentTypeError(f"{_shown(text)}: {_shown(w)} is not {self.item.what}")
        if len(set(items)) != len(items):
            raise argparse.ArgumentTypeError(f"{_shown(text)}: the same one twice")
        return items


def _host(text: str) -> bool:
    with contextlib.suppress(ValueError):
        ipaddress.ip_address(text)
        return True
    label = r"[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?"
    return len(text) <= 253 and all(re.fullmatch(label, x) for x in text.split("."))


IP_PROTOCOLS = ("tcp", "udp", "tls", "quic", "ws")
PROTOCOLS = (*IP_PROTOCOLS, "unixsock-stream", "unixpipe", "serial", "vsock")
_HOST_PORT = re.compile(r"(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+):(?P<port>[0-9]{1,5})")


def endpoint_problem(endpoint: str, listen: bool = False) -> str | None:
    """What is wrong with a Zenoh endpoint (``PROTOCOL/ADDRESS[?metadata][#config]``), or None. Zenoh itself
    checks only the slash: ``tcp/nohost`` would be a router that never answers."""
    proto, slash, rest = endpoint.partition("/")
    address = re.split(r"[?#]", rest, maxsplit=1)[0]
    if not slash or not address:
        return "not PROTOCOL/ADDRESS (e.g. tcp/192.168.1.10:7447)"
    if proto not in PROTOCOLS:
        return f"unknown protocol {proto!r} (known: {', '.join(PROTOCOLS)})"
    if proto in IP_PROTOCOLS:
        m = _HOST_PORT.fullmatch(address)
        if m is None:
            return f"{proto} needs HOST:PORT (e.g. {proto}/192.168.1.10:7447), got {address!r}"
        port = int(m["port"])
        if port > 65535 or (port == 0 and not listen):
            return f"port {port} is not one to {'listen on' if listen else 'connect to'}"
    return None


MAX_ROBOT_ID = 6  # with case ids of at most 40 characters, every message fits in 128 bytes
ROBOT = Word(f"a robot id (1 to {MAX_ROBOT_ID} letters or digits)", rf"[A-Za-z0-9]{{1,{MAX_ROBOT_ID}}}")
ROBOTS = Words(ROBOT, 1, 16)
TEAM = Word("a team name (1 to 32 letters, digits, '_' or '-')", r"[A-Za-z0-9_-]{1,32}")
HOST = Word("a host name (letters, digits, '-' and '.') or an IP address", r"[^\s/]{1,253}", _host)
IDENTITY = Word("a certificate name (robot-ID, retriever, fieldsim, router or lab)", r"[A-Za-z0-9_-]{1,40}")


def _host_port(text: str) -> bool:
    m = _HOST_PORT.fullmatch(text)
    return m is not None and 0 < int(m["port"]) <= 65535 and _host(m["host"].strip("[]"))


HOST_PORT = Word("HOST:PORT (a host name or an IPv4 address, and a port 1 to 65535), such as 127.0.0.1:3838",
                 r".{1,262}", _host_port)



@dataclass(frozen=True)
class Endpoint(Word):
    """A Zenoh endpoint; the error says what is wrong with it."""

    listen: bool = False

    def admits(self, text: str) -> bool:
        return endpoint_problem(text, self.listen) is None

    def __call__(self, text: str) -> str:
        problem = endpoint_problem(text, self.listen)
        if problem is not None:
            raise argparse.ArgumentTypeError(f"{_shown(text)}: {problem}")
        return text


LISTEN = Endpoint("a Zenoh endpoint to listen on, such as tcp/0.0.0.0:7447", "", listen=True)

class Fields(argparse.Action):
    """An option of several values of their own types (``--robot ID X Y THETA``); each use appends a tuple."""

    def __init__(self, option_strings: Sequence[str], dest: str, slots: Sequence[Callable[[str], Any]],
                 **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs=len(slots), **kwargs)
        self.slots = tuple(slots)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        out = []
        for kind, value in zip(self.slots, values, strict=True):
            try:
                out.append(kind(value))
            except argparse.ArgumentTypeError as exc:
                raise argparse.ArgumentError(self, f"{' '.join(map(_shown, values))}: {exc}") from None
        setattr(namespace, self.dest, [*(getattr(namespace, self.dest, None) or []), tuple(out)])


def _readable(path: Path, want_dir: bool) -> Path:
    what = "folder" if want_dir else "file"
    if not path.exists():
        raise argparse.ArgumentTypeError(f"{path}: no such {what}")
    if want_dir and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{path}: not a folder")
    if not want_dir and not path.is_file():
        raise argparse.ArgumentTypeError(f"{path}: not a regular file" + (" (a folder)" if path.is_dir() else ""))
    if not os.access(path, os.R_OK | (os.X_OK if want_dir else 0)):
        raise argparse.ArgumentTypeError(f"{path}: permission denied")
    return path


def _writable_parent(path: Path) -> None:
    parent = path.parent
    while not parent.exists():  # created when written; what exists must be a folder we may write in
        parent = parent.parent
    if not parent.is_dir():
        raise argparse.ArgumentTypeError(f"{path}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{path}: cannot write in {parent} (permission denied)")


@dataclass(frozen=True)
class PathArg:
    """A path option: an input that must exist, or an output that must be writable (``suffixes``: allowed
    endings of an output file, e.g. ``(".png", ".svg", ".pdf")``)."""

    kind: str  # "input_file", "input_dir", "input" (either), "output_file", "output_dir"
    suffixes: tuple[str, ...] = ()

    def __call__(self, text: str) -> Path:
        if not text.strip():
            raise argparse.ArgumentTypeError("an empty path")
        if "\x00" in text:
            raise argparse.ArgumentTypeError(f"{text!r}: a path cannot hold a NUL character")
        path = Path(text).expanduser()
        if self.kind == "input":
            return _readable(path, path.is_dir())
        if self.kind.startswith("input"):
            return _readable(path, self.kind == "input_dir")
        if self.suffixes and path.suffix.lower() not in self.suffixes:
            raise argparse.ArgumentTypeError(f"{path}: the file name must end in {' or '.join(self.suffixes)}")
        if path.exists() and (path.is_dir() != (self.kind == "output_dir")):
            raise argparse.ArgumentTypeError(f"{path}: " + ("a folder, not a file" if path.is_dir() else
                                                             "a file, not a folder"))
        if self.kind == "output_file" and (path.is_fifo() or path.is_socket()):
            raise argparse.ArgumentTypeError(f"{path}: a FIFO or a socket, not a file (the write would wait for a "
                                             "reader, after the whole run)")
        if path.exists() and not os.access(path, os.W_OK):
            raise argparse.ArgumentTypeError(f"{path}: permission denied")
        _writable_parent(path)
        return path


def input_file() -> PathArg:
    return PathArg("input_file")


def input_dir() -> PathArg:
    return PathArg("input_dir")


def input_path() -> PathArg:
    """A file or a folder that exists (a case library)."""
    return PathArg("input")


def output_file(*suffixes: str) -> PathArg:
    return PathArg("output_file", tuple(s.lower() for s in suffixes))


def output_dir() -> PathArg:
    return PathArg("output_dir")
