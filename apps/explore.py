"""The interactive explorer: a local web page on 127.0.0.1 in one of three modes.

    python apps/explore.py recordings/reference_n300_mu1.h5 [more.h5 ...]
    python apps/explore.py --grow --n 300 --mu 0.1 --out recordings/live.h5
    python apps/explore.py --watch recordings/pile.h5      # a grow run in another terminal

Needs the extra: pip install -e ".[explore]". Open the printed address; from a cluster,
tunnel it: ssh -L 5006:127.0.0.1:5006 host. See taichipile.explore.cli for every option.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from taichipile.explore.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
