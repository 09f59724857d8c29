"""The N of the paper's stress-field ensembles from this model's pile heights.

    python benchmarks/stress_inference.py campaigns/quick/summary.h5 \\
        campaigns/laptop_summary/summary.h5 --out docs/figures/stress

Prints the inference table (markdown) and the campaign's cost, and writes
``height_inference.png`` into ``--out``
(:func:`taichipile.figures.quantities.stress_ensembles.main`).
"""

from __future__ import annotations

import sys

from taichipile.figures.quantities.stress_ensembles import main

if __name__ == "__main__":
    sys.exit(main())
