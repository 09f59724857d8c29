"""``python -m taichipile.explore ...``: the explorer's command line (see ``cli``)."""

import sys

from .cli import main

if __name__ == "__main__":  # not on import (the doctest walk imports every module)
    sys.exit(main())
