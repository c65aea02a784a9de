"""The case library: file format, loading and checking, canonical plays."""

from casecoord.cases.library import CaseEntry, CaseError, Library, LibraryError, library_digest, load_library
from casecoord.cases.model import Case, CaseFile

__all__ = ["Case", "CaseEntry", "CaseError", "CaseFile", "Library", "LibraryError", "library_digest", "load_library"]
