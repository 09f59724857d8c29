"""``python apps/explore.py`` = ``taichipile explore`` (the code is taichipile.explore.cli);
needs ``pip install -e ".[explore]"`` first. Open the printed address; from a cluster,
tunnel it: ssh -L 5006:127.0.0.1:5006 host."""

import sys

from taichipile.explore.cli import main

if __name__ == "__main__":
    sys.exit(main(prog="explore.py"))
