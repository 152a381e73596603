"""The one switch lectures and tests share: quick mode.

``AGECHARGE_QUICK=1`` in the environment shortens sweeps (fewer charge times,
coarser studies) so that every lecture runs in about a minute in the test suite.
"""

import os

#: True when the environment variable ``AGECHARGE_QUICK`` is ``1``.
QUICK = os.environ.get("AGECHARGE_QUICK", "0") == "1"
