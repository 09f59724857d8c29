"""``python -m taichipile SUBCOMMAND ...`` = the ``taichipile`` console script."""

import sys

from taichipile.cli.main import main

if __name__ == "__main__":
    sys.exit(main())
