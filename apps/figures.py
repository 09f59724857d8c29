"""``python apps/figures.py`` = ``taichipile figures`` (the code is taichipile.cli.figures); needs
``pip install -e .`` first."""

import sys

from taichipile.cli.figures import main

if __name__ == "__main__":
    sys.exit(main(prog="figures.py"))
