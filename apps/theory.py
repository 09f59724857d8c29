"""``python apps/theory.py`` = ``taichipile theory`` (the code is taichipile.cli.theory); needs
``pip install -e .`` first."""

import sys

from taichipile.cli.theory import main

if __name__ == "__main__":
    sys.exit(main(prog="theory.py"))
