"""``python apps/export.py`` = ``taichipile export`` (the code is taichipile.cli.export); needs
``pip install -e .`` first."""

import sys

from taichipile.cli.export import main

if __name__ == "__main__":
    sys.exit(main(prog="export.py"))
