"""``python apps/bench.py`` = ``taichipile bench`` (the code is taichipile.cli.bench); needs
``pip install -e .`` first."""

import sys

from taichipile.cli.bench import main

if __name__ == "__main__":
    sys.exit(main(prog="bench.py"))
