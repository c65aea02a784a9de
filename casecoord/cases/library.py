"""Loading a case library: every file checked, every error reported, all or nothing."""

from __future__ import annotations

import difflib
import hashlib
import json
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

from pydantic import ValidationError

from casecoord.cases.errors import CaseError, LibraryError
from casecoord.cases.messages import explain, shown
from casecoord.cases.model import MIRROR_SUFFIX, Case, mirrored, normalised
from casecoord.cases.parts import CaseParts
from casecoord.cases.play import Play, check_joint_actions, check_structure, plan
from casecoord.cases.yamlio import Mark, YamlLimitError, YamlSyntaxError, format_path, load_yaml, locate
from casecoord.config.field import FieldConfig, LibraryLimits
from casecoord.config.retrieval import RetrievalConfig

CASE_SUFFIXES = (".yaml", ".yml")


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


@dataclass(frozen=True, eq=False)  # a library is itself (its digest says whether two hold the same cases)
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
            close = difflib.get_close_matches(case_id, self.by_id, n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise KeyError(f"unknown case id {case_id!r}{hint}") from None


def library_digest(cases: Iterable[Case]) -> str:
    """SHA-256 over the canonical JSON of the cases, sorted by id (file names and order do not matter). A case
    without a set play hashes as before the field existed."""
    canon = [c.model_dump(mode="json", by_alias=True, exclude={"set_play"} if c.set_play is None else None)
             for c in sorted(cases, key=lambda c: c.id)]
    blob = json.dumps(canon, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False)
    return hashlib.sha256(blob.encode()).hexdigest()


def case_files(paths: Iterable[str | Path], max_files: int = 1000) -> tuple[list[Path], list[CaseError]]:
    """The case files named by ``paths`` (directories are searched recursively, for at most ``max_files`` case
    files each), sorted."""
    files: list[Path] = []
    errors: list[CaseError] = []
    for p in map(Path, paths):
        if p.is_dir():
            found: list[Path] = []
            for root, _, names in os.walk(p):
                found += (q for q in (Path(root, n) for n in names) if q.suffix in CASE_SUFFIXES and q.is_file())
                if len(found) > max_files:
                    break
            if len(found) > max_files:
                errors.append(CaseError(str(p), 1, 1, "(directory)", f"more than {max_files} case files (*.yaml, "
                                        "*.yml) under it, the limit for a library folder ([library] max_files in "
                                        "field.toml): is it the library's folder? Name it, or raise the limit"))
                continue
            if not found:
                errors.append(CaseError(str(p), 1, 1, "(directory)", "no case files (*.yaml, *.yml) found"))
            files.extend(sorted(found))
        elif p.is_file():
            files.append(p)
        elif p.exists():
            errors.append(CaseError(str(p), 1, 1, "(file)", "not a plain file or a directory"))
        else:
            errors.append(CaseError(str(p), 1, 1, "(file)", "no such file or directory"))
    seen: set[Path] = set()
    unique = []
    for f in files:  # a file named twice is read once
        if f.resolve() not in seen:
            seen.add(f.resolve())
            unique.append(f)
    return unique, errors


def _explained(errors: Sequence[Any]) -> list[tuple[tuple[Any, ...], str]]:
    """Pydantic's errors of one case in the coach's words; a missing field next to a misspelt one says so."""
    unknown: dict[tuple[Any, ...], list[str]] = {}
    for e in errors:
        if e["type"] == "extra_forbidden" and e["loc"]:
            unknown.setdefault(tuple(e["loc"][:-1]), []).append(str(e["loc"][-1]))
    out = []
    for e in errors:
        loc, message = explain(e)
        if e["type"] == "missing" and loc:
            close = difflib.get_close_matches(str(loc[-1]), unknown.get(loc[:-1], []), n=1, cutoff=0.7)
            if close:
                message += f" (is {close[0]!r} a misspelling of it?)"
        out.append((loc, message))
    return out


class _Checked(NamedTuple):
    case: Case | None  # normalised; None unless the case is valid
    play: Play | None
    problems: list[tuple[tuple[Any, ...], str]]  # (path into the case, message), types and semantics alike
    id: str | None  # the id, when it is valid (for duplicate ids, even in a case that is not)


def _check(item: Any, config: FieldConfig, retrieval: RetrievalConfig) -> _Checked:
    """Every check of one case in file form (or a model): each runs on the parts of the case that are valid."""
    try:
        case = item if isinstance(item, Case) else Case.model_validate(item)
    except ValidationError as exc:
        case = None
        problems = _explained(exc.errors())
        parts = CaseParts.parse(item)
    else:
        problems = []
        parts = CaseParts.of(case)
    if parts is None:
        return _Checked(None, None, problems, None)
    more, plannable = check_structure(parts, config.field)
    problems += more
    play = None
    if plannable:
        whole = case if case is not None else parts.stand_in()
        if whole is not None:
            whole = normalised(whole)
            play, more = plan(whole, config.field, config.plays, retrieval)
            if case is not None:
                case = whole
        else:
            _, more = check_joint_actions(parts.roles or (), parts.solution or {})
        problems += more
    if problems or play is None:
        return _Checked(None, None, problems, parts.id)
    return _Checked(case, play, problems, parts.id)


class _Loaded(NamedTuple):
    case: Case | None  # None: a case with errors, kept for its id
    play: Play | None
    file: str
    mark: Mark
    id_mark: Mark
    id: str
    prefix: tuple[Any, ...] = ()  # the case's path in its file
    mirror_mark: Mark | None = None  # where 'mirror' is written, if it is


def _read_text(path: Path, limits: LibraryLimits) -> tuple[str | None, CaseError | None]:
    """The file's text, refused by its size before it is read (at most ``max_file_bytes`` are ever read)."""
    name = str(path)
    limit = limits.max_file_bytes

    def too_big(size: str) -> CaseError:
        return CaseError(
            name, 1, 1, "(file)",
            f"the file has {size} bytes, more than the limit of {limit:,} bytes for a case file ([library] "
            "max_file_bytes in field.toml): split it into several files, or raise the limit",
        )

    try:
        size = path.stat().st_size
        if size > limit:
            return None, too_big(f"{size:,}")
        with path.open("rb") as fh:
            raw = fh.read(limit + 1)
    except OSError as exc:
        return None, CaseError(name, 1, 1, "(file)", f"cannot read: {exc.strerror or exc}")
    if len(raw) > limit:  # it grew since, or it is not a plain file
        return None, too_big(f"more than {limit:,}")
    try:
        return raw.decode("utf-8-sig"), None
    except UnicodeDecodeError as exc:
        line_start = raw.rfind(b"\n", 0, exc.start) + 1
        line = raw.count(b"\n", 0, exc.start) + 1
        column = len(raw[line_start : exc.start].decode("utf-8", errors="replace")) + 1
        return None, CaseError(
            name, line, column, "(file)",
            f"not UTF-8 text: the byte 0x{raw[exc.start]:02x} cannot be read (save the file as UTF-8)",
        )


def _read_file(
    path: Path, config: FieldConfig, retrieval: RetrievalConfig
) -> tuple[list[_Loaded], list[CaseError]]:
    name = str(path)
    limits = config.library
    text, error = _read_text(path, limits)
    if text is None:
        return [], [error] if error else []
    try:
        data, marks, yaml_problems = load_yaml(text, limits.max_values)
    except YamlLimitError as exc:
        message = (
            f"{exc.message}, the limit ([library] max_values in field.toml, aliases counted as what they stand "
            f"for): {'write the values out' if exc.alias else 'split the file'}, or raise the limit"
        )
        return [], [CaseError(name, exc.mark.line, exc.mark.column, "(file)", message)]
    except YamlSyntaxError as exc:
        return [], [CaseError(name, exc.mark.line, exc.mark.column, "(yaml)", exc.message)]
    errors = [CaseError(name, p.mark.line, p.mark.column, format_path(p.path), p.message) for p in yaml_problems]

    if isinstance(data, dict):
        items: list[tuple[tuple[Any, ...], Any]] = [((), data)]
    elif isinstance(data, list):
        items = [((i,), item) for i, item in enumerate(data)]
    else:
        got = "an empty file" if data is None else shown(data)
        return [], [*errors, CaseError(name, 1, 1, "(file)", f"expected a case or a list of cases, got {got}")]

    def err(prefix: tuple[Any, ...], loc: tuple[Any, ...], message: str) -> CaseError:
        _, mark = locate(data, marks, (*prefix, *loc))
        return CaseError(name, mark.line, mark.column, format_path((*prefix, *loc)), message)

    loaded: list[_Loaded] = []
    for prefix, item in items:
        checked = _check(item, config, retrieval)
        errors.extend(err(prefix, loc, msg) for loc, msg in checked.problems)
        if checked.id is not None:
            case_mark = marks.get(prefix, Mark(1, 1))
            id_mark = marks.get((*prefix, "id"), case_mark)
            mirror_mark = marks.get((*prefix, "mirror"), id_mark)
            loaded.append(
                _Loaded(checked.case, checked.play, name, case_mark, id_mark, checked.id, prefix, mirror_mark)
            )
    errors.sort(key=lambda e: (e.line, e.column))
    return loaded, errors


def _assemble(
    loaded: Iterable[_Loaded], errors: list[CaseError], files: Sequence[str], config: FieldConfig,
    retrieval: RetrievalConfig,
) -> Library:
    """Reject duplicate ids, add the mirrored twins, and build the library, or raise with every error."""
    entries: list[CaseEntry] = []
    seen: dict[str, _Loaded] = {}
    for item in loaded:
        case, play, file, mark, id_mark, case_id, prefix, mirror_mark = item
        if case_id in seen:
            first = seen[case_id]
            errors.append(
                CaseError(
                    file, id_mark.line, id_mark.column, format_path((*prefix, "id")),
                    f"duplicate case id {case_id!r}, first defined at {first.file}:{first.id_mark.line}",
                )
            )
            continue
        seen[case_id] = item
        if case is None or play is None:
            continue
        entries.append(CaseEntry(case, file, mark.line, False, play))
        if case.mirror:
            twin = mirrored(case)
            if twin.model_dump() == case.model_copy(update={"id": twin.id, "mirror": False}).model_dump():
                at = mirror_mark or id_mark
                errors.append(
                    CaseError(
                        file, at.line, at.column, format_path((*prefix, "mirror")),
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
    paths: Iterable[str | Path] | str | Path,
    config: FieldConfig | None = None,
    retrieval: RetrievalConfig | None = None,
) -> Library:
    """Load and check every case file under ``paths`` (one path or several); raise :class:`LibraryError`
    listing all problems."""
    if isinstance(paths, str | Path):
        paths = [paths]
    config = config or FieldConfig()
    retrieval = retrieval or RetrievalConfig()
    files, errors = case_files(paths, config.library.max_files)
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
        checked = _check(item, config, retrieval)
        errors += [CaseError(source, i + 1, 1, format_path(loc), msg) for loc, msg in checked.problems]
        if checked.id is not None:
            loaded.append(_Loaded(checked.case, checked.play, source, where, where, checked.id))
    return _assemble(loaded, errors, [source], config, retrieval)
