"""What a daemon's process leaves out: OpenSSL.

Nothing in ``fieldsim``, ``robotd`` or ``retrieverd`` needs Python's OpenSSL bindings: Zenoh's TLS is its own
(rustls, in its Rust library), and the hashes and HMACs they use (the library's digest, message tags, seeds)
are also built into CPython, with the same results. Yet ``asyncio`` imports ``ssl`` and ``hashlib`` imports
``_hashlib``, and the two load libssl and libcrypto: 4-5 MB of every daemon's resident memory, which a 7-robot
team pays nine times on one host (docs/architecture.md, "The daemons").

So, when this process runs one of the daemons (its console script, or ``python -m <daemon>.daemon``), this marks
``ssl``, ``_ssl`` and ``_hashlib`` as absent before anything imports them; every other program that imports
casecoord keeps them. ``CASECOORD_OPENSSL=1`` in a daemon's environment keeps them too (say, for a plugin that
talks HTTPS). It runs first in ``casecoord/__init__.py`` and imports nothing of casecoord.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

DAEMONS = ("fieldsim", "robotd", "retrieverd")
LEFT_OUT = ("ssl", "_ssl", "_hashlib")
_WITH_VALUE = {"-X", "-W", "--check-hash-based-pycs"}  # the interpreter's options that take the next argument


def daemon_program(argv: Sequence[str]) -> str | None:
    """The daemon a command line (``sys.orig_argv``: the interpreter first) runs, or None."""
    args = list(argv[1:])
    i = 0
    while i < len(args):
        a = args[i]
        if a == "-c" or a == "-":
            return None
        if a == "-m":
            module = args[i + 1] if i + 1 < len(args) else ""
            name = module.removesuffix(".daemon")
            return name if module != name and name in DAEMONS else None
        if a in _WITH_VALUE:
            i += 2
            continue
        if a.startswith("-"):
            i += 1
            continue
        name = os.path.basename(a)
        return name if name in DAEMONS else None
    return None


def apply() -> str | None:
    """Leave OpenSSL out of this process if it runs a daemon; the daemon's name, or None."""
    name = daemon_program(sys.orig_argv)
    if name is None or os.environ.get("CASECOORD_OPENSSL", "") not in ("", "0"):
        return None
    for module in LEFT_OUT:
        sys.modules.setdefault(module, None)  # type: ignore[arg-type]  # None: an ImportError on import
    return name


apply()
