"""``python -m dogwalk``: the ``dogwalk`` command line (see :mod:`dogwalk.cli`)."""

import sys

from dogwalk.cli import main

sys.exit(main())
