"""``python apps/grow.py`` = ``taichipile grow`` (the code is taichipile.cli.grow); needs
``pip install -e .`` first."""

import sys

from taichipile.cli.grow import main

if __name__ == "__main__":
    sys.exit(main(prog="grow.py"))
