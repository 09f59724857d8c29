"""``python apps/ensemble.py`` = ``taichipile ensemble`` (the code is
taichipile.cli.ensemble); needs ``pip install -e .`` first."""

import sys

from taichipile.cli.ensemble import main

if __name__ == "__main__":
    sys.exit(main(prog="ensemble.py"))
