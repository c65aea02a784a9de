"""What a daemon's process leaves out: OpenSSL.

Nothing in ``fieldsim``, ``robotd`` or ``retrieverd`` needs Python's OpenSSL bindings: Zenoh's TLS is its own
(rustls, in its Rust library), and the hashes and HMACs they use (the library's digest, message tags, seeds)
are also built into CPython, with the same results. Yet ``asyncio`` imports ``ssl`` and ``hashlib`` imports
``_hashlib``, and the two load libssl and libcrypto: 4-5 MB of every daemon's resident memory, which a 7-robot
team pays nine times on one host (docs/architecture.md, "The daemons").

So each daemon's program (``robotd/__main__.py`` and its twins: the console scripts and ``python -m robotd``)
calls :func:`leave_out_openssl` before it imports anything else; every other program keeps OpenSSL, and nothing
happens on import. ``CASECOORD_OPENSSL=1`` in a daemon's environment keeps it too (say, for a plugin that
talks HTTPS). Imports nothing of casecoord.
"""

from __future__ import annotations

import os
import sys

LEFT_OUT = ("ssl", "_ssl", "_hashlib")
KEEP_ENV = "CASECOORD_OPENSSL"


def leave_out_openssl() -> bool:
    """Mark ``ssl``, ``_ssl`` and ``_hashlib`` as absent in this process (an import of one raises ImportError, and
    ``hashlib`` falls back to CPython's own hashes), unless ``CASECOORD_OPENSSL=1``; True when they are left out.
    Call it before anything imports them."""
    if os.environ.get(KEEP_ENV, "") not in ("", "0"):
        return False
    for module in LEFT_OUT:
        sys.modules.setdefault(module, None)  # type: ignore[arg-type]  # None: an ImportError on import
    return True
