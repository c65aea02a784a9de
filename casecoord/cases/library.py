"""Loading a case library: every file checked, every error reported, all or nothing."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

from pydantic import ValidationError

from casecoord.cases.model import MIRROR_SUFFIX, Case, mirrored, normalised
from casecoord.cases.play import Play, check_structure, plan
from casecoord.cases.yamlio import Mark, YamlSyntaxError, format_path, load_yaml, locate
from casecoord.config import FieldConfig, RetrievalConfig

CASE_SUFFIXES = (".yaml", ".yml")


@dataclass(frozen=True, slots=True)
class CaseError:
    file: str
    line: int
    column: int
    path: str
    message: str

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}: {self.path}: {self.message}"


class LibraryError(Exception):
    """An invalid case library; ``errors`` holds every problem found, in file order."""

    def __init__(self, errors: Sequence[CaseError]) -> None:
        self.errors = list(errors)
        files = len({e.file for e in self.errors})
        super().__init__(
            f"invalid case library: {len(self.errors)} error(s) in {files} file(s)\n"
            + "\n".join(str(e) for e in self.errors)
        )

    def report(self) -> str:
        return str(self)


@dataclass(frozen=True, slots=True)
class CaseEntry:
    """A loaded case: normalised (we defend -x), with its source and canonical play."""

    case: Case
    file: str
    line: int
    mirrored: bool
    play: Play

    @property
    def id(self) -> str:
        return self.case.id

    @property
    def base_id(self) -> str:
        return self.case.id.removesuffix(MIRROR_SUFFIX) if self.mirrored else self.case.id


@dataclass(frozen=True)
class Library:
    entries: tuple[CaseEntry, ...]
    files: tuple[str, ...]
    config: FieldConfig
    retrieval: RetrievalConfig
    by_id: dict[str, CaseEntry] = field(init=False, repr=False)
    digest: str = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "by_id", {e.id: e for e in self.entries})
        object.__setattr__(self, "digest", library_digest(e.case for e in self.entries))

    def __repr__(self) -> str:
        return f"Library({len(self.entries)} cases from {len(self.files)} file(s), digest {self.digest[:16]})"

    def __len__(self) -> int:
        return len(self.entries)

    def get(self, case_id: str) -> CaseEntry:
        """The entry for ``case_id``; raises ``KeyError`` with close matches when unknown."""
        try:
            return self.by_id[case_id]
        except KeyError:
            import difflib

            close = difflib.get_close_matches(case_id, self.by_id, n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise KeyError(f"unknown case id {case_id!r}{hint}") from None


def library_digest(cases: Iterable[Case]) -> str:
    """SHA-256 over the canonical JSON of the cases, sorted by id (file names and order do not matter)."""
    canon = [c.model_dump(mode="json", by_alias=True) for c in sorted(cases, key=lambda c: c.id)]
    blob = json.dumps(canon, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False)
    return hashlib.sha256(blob.encode()).hexdigest()


def case_files(paths: Iterable[str | Path]) -> tuple[list[Path], list[CaseError]]:
    """The case files named by ``paths`` (directories are searched recursively), sorted."""
    files: list[Path] = []
    errors: list[CaseError] = []
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted(q for q in p.rglob("*") if q.suffix in CASE_SUFFIXES and q.is_file())
            if not found:
                errors.append(CaseError(str(p), 1, 1, "(directory)", "no case files (*.yaml, *.yml) found"))
            files.extend(found)
        elif p.is_file():
            files.append(p)
        else:
            errors.append(CaseError(str(p), 1, 1, "(file)", "no such file or directory"))
    seen: set[Path] = set()
    unique = []
    for f in files:  # a file named twice is read once
        if f.resolve() not in seen:
            seen.add(f.resolve())
            unique.append(f)
    return unique, errors


_PATTERN_HINTS = {
    r"^tm[1-4]$": "is not a role; roles are tm1, tm2, tm3, tm4",
    r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$": "is not a valid case id: use letters, digits, '_', '.', '-' "
    "('~' is reserved for generated mirrored twins)",
}


def _message(err: Any) -> str:
    kind = err["type"]
    if kind == "string_pattern_mismatch":
        hint = _PATTERN_HINTS.get(err.get("ctx", {}).get("pattern", ""))
        if hint:
            return f"{err['input']!r} {hint}"
    if kind == "missing":
        return "required field is missing"
    if kind == "extra_forbidden":
        return f"unknown field {err['loc'][-1]!r}"
    if kind == "value_error":
        return err["msg"].removeprefix("Value error, ")
    return err["msg"]


class _Loaded(NamedTuple):
    case: Case
    play: Play
    file: str
    mark: Mark
    id_mark: Mark


def _check(case: Case, config: FieldConfig, retrieval: RetrievalConfig) -> tuple[Case, Play | None, list]:
    """Normalise a parsed case and run every semantic check: (case, play or None, [(path, message)])."""
    case = normalised(case)
    problems, plannable = check_structure(case, config.field)
    play = None
    if plannable:
        play, more = plan(case, config.field, config.plays, retrieval)
        problems += more
    return case, play, problems


def _read_file(
    path: Path, config: FieldConfig, retrieval: RetrievalConfig
) -> tuple[list[_Loaded], list[CaseError]]:
    name = str(path)
    errors: list[CaseError] = []
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        return [], [CaseError(name, 1, 1, "(file)", f"cannot read: {exc}")]
    try:
        data, marks, yaml_problems = load_yaml(text)
    except YamlSyntaxError as exc:
        return [], [CaseError(name, exc.mark.line, exc.mark.column, "(yaml)", exc.message)]
    for p in yaml_problems:
        errors.append(CaseError(name, p.mark.line, p.mark.column, format_path(p.path), p.message))

    if isinstance(data, dict):
        items: list[tuple[tuple[Any, ...], Any]] = [((), data)]
    elif isinstance(data, list):
        items = [((i,), item) for i, item in enumerate(data)]
    else:
        got = "an empty file" if data is None else type(data).__name__
        return [], [*errors, CaseError(name, 1, 1, "(file)", f"expected a case or a list of cases, got {got}")]

    def err(prefix: tuple[Any, ...], loc: tuple[Any, ...], message: str) -> CaseError:
        _, mark = locate(data, marks, (*prefix, *loc))
        return CaseError(name, mark.line, mark.column, format_path((*prefix, *loc)), message)

    loaded: list[_Loaded] = []
    for prefix, item in items:
        try:
            parsed = Case.model_validate(item)
        except ValidationError as exc:
            errors.extend(err(prefix, tuple(e["loc"]), _message(e)) for e in exc.errors())
            continue
        case, play, problems = _check(parsed, config, retrieval)
        if problems or play is None:
            errors.extend(err(prefix, loc, msg) for loc, msg in problems)
            continue
        case_mark = marks.get(prefix, Mark(1, 1))
        loaded.append(_Loaded(case, play, name, case_mark, marks.get((*prefix, "id"), case_mark)))
    return loaded, errors


def _assemble(
    loaded: Iterable[_Loaded], errors: list[CaseError], files: Sequence[str], config: FieldConfig,
    retrieval: RetrievalConfig,
) -> Library:
    """Reject duplicate ids, add the mirrored twins, and build the library, or raise with every error."""
    entries: list[CaseEntry] = []
    seen: dict[str, _Loaded] = {}
    for item in loaded:
        case, play, file, mark, id_mark = item
        if case.id in seen:
            first = seen[case.id]
            errors.append(
                CaseError(
                    file, id_mark.line, id_mark.column, "id",
                    f"duplicate case id {case.id!r}, first defined at {first.file}:{first.id_mark.line}",
                )
            )
            continue
        seen[case.id] = item
        entries.append(CaseEntry(case, file, mark.line, False, play))
        if case.mirror:
            twin = mirrored(case)
            if twin.model_dump() == case.model_copy(update={"id": twin.id, "mirror": False}).model_dump():
                errors.append(
                    CaseError(
                        file, id_mark.line, id_mark.column, "mirror",
                        f"case {case.id!r} is symmetric in y, so its mirrored twin would duplicate it; "
                        "set 'mirror: false'",
                    )
                )
                continue
            twin_play, _ = plan(twin, config.field, config.plays, retrieval)
            assert twin_play is not None, "a mirrored valid case is valid"
            entries.append(CaseEntry(twin, file, mark.line, True, twin_play))
    if not errors and not entries:
        errors.append(CaseError("(library)", 1, 1, "(library)", "the library holds no cases"))
    if errors:
        raise LibraryError(errors)
    return Library(tuple(entries), tuple(files), config, retrieval)


def load_library(
    paths: Iterable[str | Path],
    config: FieldConfig | None = None,
    retrieval: RetrievalConfig | None = None,
) -> Library:
    """Load and check every case file under ``paths``; raise :class:`LibraryError` listing all problems."""
    config = config or FieldConfig()
    retrieval = retrieval or RetrievalConfig()
    files, errors = case_files(paths)
    loaded: list[_Loaded] = []
    for path in files:
        file_loaded, file_errors = _read_file(path, config, retrieval)
        loaded += file_loaded
        errors += file_errors
    return _assemble(loaded, errors, [str(f) for f in files], config, retrieval)


def library_from_cases(
    cases: Iterable[Case | dict],
    config: FieldConfig | None = None,
    retrieval: RetrievalConfig | None = None,
    source: str = "(memory)",
) -> Library:
    """A library from case models or dicts (synthetic libraries, tests); errors name the case's index as line."""
    config = config or FieldConfig()
    retrieval = retrieval or RetrievalConfig()
    errors: list[CaseError] = []
    loaded: list[_Loaded] = []
    for i, item in enumerate(cases):
        where = Mark(i + 1, 1)
        try:
            parsed = item if isinstance(item, Case) else Case.model_validate(item)
        except ValidationError as exc:
            errors += [CaseError(source, i + 1, 1, format_path(tuple(e["loc"])), _message(e)) for e in exc.errors()]
            continue
        case, play, problems = _check(parsed, config, retrieval)
        if problems or play is None:
            errors += [CaseError(source, i + 1, 1, format_path(loc), msg) for loc, msg in problems]
            continue
        loaded.append(_Loaded(case, play, source, where, where))
    return _assemble(loaded, errors, [source], config, retrieval)
