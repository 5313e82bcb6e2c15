"""Test-wide settings: the procedural world's set cache is off unless a test turns it on.

Tests then never read or write the user's ``~/.cache/aecnav``, and every world generates its set as
the test describes it (tests/sims/test_set_cache.py turns the cache on in a temporary folder).
"""

import os

os.environ["AECNAV_CACHE_DIR"] = "off"
