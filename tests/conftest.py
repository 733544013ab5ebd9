"""Shared fixtures (helpers live in tests/helpers.py)."""

import os
import tempfile

# Hypothesis keeps caches in ./.hypothesis even with database=None: keep them out of the checkout.
os.environ.setdefault("HYPOTHESIS_STORAGE_DIRECTORY", os.path.join(tempfile.gettempdir(), "dogwalk-hypothesis"))
