"""``fieldsim`` and ``python -m fieldsim``: the simulated field as a daemon (:mod:`fieldsim.daemon`).

The program first leaves OpenSSL out of the process (:func:`casecoord.lean.leave_out_openssl`) and asks for the
compiled hot modules (:func:`casecoord.accel.enable`), then imports the daemon: both must come before anything
else is imported.
"""

import sys

from casecoord import lean

lean.leave_out_openssl()  # first: accel's hashlib would load OpenSSL's

from casecoord import accel  # noqa: E402  (the order is the point)

accel.enable()

from fieldsim.daemon import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
