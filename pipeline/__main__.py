"""``python -m pipeline`` is not the command line: the library holds no
dispatcher (it would have to import the application, ``stages``). Say where
the command is instead of a bare "cannot be directly executed"."""

import sys

print("xenoloop: the command line is `xenoloop COMMAND ...` or `python -m stages COMMAND ...` "
      "(pipeline/ is the library)", file=sys.stderr)
sys.exit(2)
