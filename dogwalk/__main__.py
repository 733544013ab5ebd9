"""``python -m dogwalk_env``: the ``dogwalk`` command line (see :mod:`dogwalk_env.cli`)."""

import sys

from dogwalk_env.cli import main

sys.exit(main())
