"""``python -m hdloc``: the command line (:mod:`hdloc.cli`)."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
