"""``taichipile theory``: key numbers of the continuum theory, and the paper's theory figures.

    taichipile theory --phi 0.36 --beta 3 [--N 1000] [--plots DIR]

Prints s_ij at the axis (inward integration and propagator), the naive exponential of the
paper's eq. (M) for comparison, the singular points, Y^2 extremes and where Y^2 > 1, the centre
series for the tanh closure and for the paper's fitted alpha, beta, gamma, alpha_c, alpha_sing,
the length scales for N grains, the bottom model's dip, and the critical angle of the tanh
closure. ``--plots DIR`` writes numsol.png, stab.png, szzxxfig.png, half.png, dip.png, fit.png
and psifit2.png. A bad argument prints one line and exits with status 2.
"""

from __future__ import annotations

import functools
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .. import cli

PROG = "taichipile theory"


def _fmt(v: Any) -> str:
    if v is None:
        return "does not exist"
    if isinstance(v, float):
        return f"{v:.10g}"
    if isinstance(v, tuple | list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_fmt(x)}" for k, x in v.items()) + "}"
    return str(v)


def _print(d: dict[str, Any], indent: int = 0) -> None:
    pad = "  " * indent
    for k, v in d.items():
        if isinstance(v, dict) and (len(v) > 4 or any(isinstance(x, dict) for x in v.values())):
            print(f"{pad}{k}:")
            _print(v, indent + 1)
        else:
            print(f"{pad}{k}: {_fmt(v)}")


def build_parser(prog: str = PROG) -> cli.Parser:
    ap = cli.Parser(prog=prog, description="Key numbers of the continuum theory, and its figures.")
    num = cli.number()  # finite; the ranges are key_numbers' (one home, in the library)
    ap.add_argument("--phi", type=num, default=0.36, help="angle of repose [rad], [1e-6, pi/4)")
    ap.add_argument("--beta", type=num, default=3.0, help="beta of eq. (psifit), (0, 1000]")
    ap.add_argument("--N", type=num, default=1000.0, help="number of grains, [1, 1e15]")
    ap.add_argument("--plots", type=Path, default=None, help="write the PNG figures here")
    return ap


def main(argv: Sequence[str] | None = None, prog: str = PROG) -> int:
    """``taichipile theory``: exit 0 printed, 2 bad input, 130 interrupted."""
    return cli.run(prog, functools.partial(_main, prog=prog), argv)


def _main(argv: Sequence[str] | None, prog: str) -> int:
    args = build_parser(prog).parse_args(argv)
    if args.plots is not None:
        cli.output_dir(args.plots, "--plots")  # before the computation, not after it

    from taichipile.theory.report import key_numbers

    try:
        numbers = key_numbers(args.phi, args.beta, args.N)
    except (ValueError, ArithmeticError) as exc:  # a corner of the ranges the theory misses
        sys.stderr.write(f"{prog}: error: {cli.one_line(exc)}\n")
        return 2
    print(
        f"# taichipile theory: phi = {args.phi:g} rad ({math.degrees(args.phi):.4g} deg), "
        f"tanh closure beta = {args.beta:g}, N = {args.N:g}"
    )
    _print(numbers)
    if args.plots is not None:
        from taichipile._io import reason
        from taichipile.theory.plots import theory_figures

        phis = sorted({0.1, 0.2, 0.3, round(args.phi, 6), 0.45})
        try:
            written = theory_figures(args.plots, phi_values=phis, beta=args.beta, N=args.N)
        except (OSError, ValueError) as exc:  # a full disk, a planted link: one line
            why = reason(exc) if isinstance(exc, OSError) else cli.one_line(exc)
            sys.stderr.write(
                f"{prog}: error: --plots {args.plots}: a figure could not be written ({why})\n"
            )
            return 2
        for p in written:
            print(f"wrote {p}")
    return 0
