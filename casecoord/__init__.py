"""casecoord: explicit, case-based multi-robot coordination for robot soccer (the shared core library)."""

from casecoord import lean  # noqa: F401  (first: a daemon leaves OpenSSL out, before anything imports it)
from casecoord.accel import extend

__path__ = extend(__path__, __name__)  # the compiled modules, when they match their sources (casecoord.accel)
