"""The errors of a case library: every problem of every file, each with its place (file, line, column, field).
Plain classes with nothing to import, so a command line can catch them without loading the library's models."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass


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
