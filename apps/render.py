"""``python apps/render.py`` = ``taichipile render`` (the code is taichipile.cli.render); needs
``pip install -e .`` first."""

import sys

from taichipile.cli.render import main

if __name__ == "__main__":
    sys.exit(main(prog="render.py"))
