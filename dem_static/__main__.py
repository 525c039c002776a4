"""``python -m dem_static``: the ``dem-static`` command line."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
