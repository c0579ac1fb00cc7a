"""``python -m stages COMMAND ...``: the same as the ``xenoloop`` command."""

import sys

from stages.cli import main

sys.exit(main())
