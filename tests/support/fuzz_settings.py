"""The hypothesis settings of the parser properties: bounded in the normal suite.

200 examples each (a few seconds), no per-example deadline (the machine is shared and
loaded), derandomized so CI is deterministic. ``SITL_FUZZ_EXAMPLES=N`` runs N examples
(e.g. 20000 for a long hunt) with fresh random draws.
"""

import os

from hypothesis import settings

FUZZ_EXAMPLES = int(os.environ.get("SITL_FUZZ_EXAMPLES", "200"))
FUZZ = settings(
    max_examples=FUZZ_EXAMPLES,
    deadline=None,
    derandomize="SITL_FUZZ_EXAMPLES" not in os.environ,
)
