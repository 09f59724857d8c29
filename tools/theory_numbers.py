"""The numbers quoted in docs/theory.md that apps/theory.py does not print.

Run:  python tools/theory_numbers.py      (numpy/scipy only; about a minute on one core)
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from taichipile import theory as th  # noqa: E402
from taichipile.theory.report import critical_phi  # noqa: E402

PHI9 = math.pi / 9


def main() -> None:
    psi = th.TanhPsi(PHI9, 3.0)
    sol = th.solve_from_surface(PHI9, psi)
    t = sol.t
    print("## accuracy at the axis, phi = pi/9, tanh beta = 3")
    m = sol.moments
    print(f"  int s_zz - 1/2                 = {m['s_zz'][0] - 0.5:+.2e}")
    print(f"  int s_xz - t s_xx(0)/2         = {m['s_xz'][0] - t * sol.axis['s_xx'] / 2:+.2e}")
    print(f"  3 int S s_zz - t int s_xz - 1/2 = {3 * m['s_zz'][1] - t * m['s_xz'][0] - 0.5:+.2e}")
    print(f"  3 int S s_xz - t int s_xx      = {3 * m['s_xz'][1] - t * m['s_xx'][0]:+.2e}")
    for n in (1000, 4000, 16000):
        p = th.propagator(PHI9, psi, n=n)
        print(f"  propagator n={n:5d}: s_zz(0) - inward = {p.s()[1] - sol.axis['s_zz']:+.2e}")
    loose = th.solve_from_surface(PHI9, psi, rtol=1e-10, atol=1e-13)
    print(f"  rtol 1e-10 vs 1e-13: s_zz(0) {loose.axis['s_zz'] - sol.axis['s_zz']:+.2e}")
    print("## naive exponential exp(int_S^1 B) against the solution")
    for S in (0.5, 0.2, 0.1, 0.05, 0.02, 0.01):
        nv = th.naive_exponential(PHI9, psi, S)
        print(f"  S={S:5.2f}: naive s_zz={nv['s_zz']:+.6f}  solution s_zz={sol.at(S)[2]:.6f}")
    c = th.B_commutator(PHI9, psi, 0.3, 0.7)
    print(f"  [B(0.3), B(0.7)] = {np.array2string(c, precision=4)}")
    print("## series against the ODE near the axis (slopes of log|diff| on S in [0.005, 0.03])")
    for phi in (PHI9, 0.36):
        p_ = th.TanhPsi(phi, 3.0)
        s_ = th.solve_from_surface(phi, p_)
        cs = th.CentreSeries(phi, p_, s_.M)
        cmp = cs.compare(s_, np.geomspace(0.005, 0.03, 8), orders=(0, 2, 4, 6))
        sl = {k: round(v, 3) for k, v in cmp["slope"].items()}
        print(f"  phi={phi:.4f}: m2={cs.m2:.4f} slopes {sl} radius {cs.radius:.3f}")
    print("## critical angle of the tanh closure (Y^2 > 1 somewhere below it)")
    for beta in (1.0, 2.0, 3.0, 5.0):
        print(f"  beta={beta}: phi_crit = {critical_phi(beta, lo=0.01, hi=0.7)}")
    print("## Y^2 for the tanh closure at beta = 3")
    for phi in (0.05, 0.1, 0.15, 0.2, 0.3, PHI9, 0.36, 0.45, 0.55, 0.65):
        s_ = th.solve_from_surface(phi, th.TanhPsi(phi, 3.0))
        ex = s_.Y2_extremes()
        y0 = s_.Y2(0.0) if s_.reaches_axis else None
        print(
            f"  phi={phi:.4f}: axis {s_.reaches_axis}, Y2(0)={y0}"
            f", max {ex['max']:.4f} at {ex['S_max']:.3f}, Y2>1 on {s_.unstable_intervals()}"
            + ("" if s_.reaches_axis else f" [{s_.message}]")
        )
    print("## Y(1) when Psi(1) differs from eq. (psi1), phi = pi/9")
    for psi1 in (0.45, 0.55, th.psi_surface(PHI9), 0.7, 0.8):
        s_ = th.solve_from_surface(PHI9, th.TanhPsi(PHI9, 3.0, psi1=psi1))
        print(
            f"  Psi(1)={psi1:.4f}: Y2(1)={th.Y2_surface(PHI9, psi1):.5f}, from the solution at "
            f"1-1e-7: {s_.Y2(1 - 1e-7):.5f}; Y2>1 on {s_.unstable_intervals()}"
        )
    print("## phi -> 0 (tanh beta = 3): s_zz(0), s_xx(0), max Y2")
    for phi in (0.02, 0.01, 0.005, 0.0025):
        s_ = th.solve_from_surface(phi, th.TanhPsi(phi, 3.0))
        print(
            f"  phi={phi}: s_zz(0)={s_.axis['s_zz']:.6f} s_xx(0)={s_.axis['s_xx']:.6f} "
            f"Y2(0)={s_.Y2(0.0):.3f}"
        )
    print("## bottom: quartic (default slope0), dip depth (p_peak - p(0))/p_peak at S_peak")
    for S_m in (0.5, 0.6, 0.7, 0.75, 0.78):
        row = []
        for phi in (0.1, 0.2, 0.3, 0.36, 0.45):
            b = th.BottomPsi(phi, S_m)
            s_ = th.solve_from_surface(phi, b)
            d = th.dip(s_)
            row.append("n/a" if d is None else f"{d.depth:.4f}@{d.S_peak:.3f}(a2={b.a2:+.2f})")
        flat = th.BottomPsi.slope0_flat(S_m, 1.0)
        lo, hi = th.BottomPsi.slope0_range(S_m, 1.0)
        print(
            f"  S_m={S_m}: slope0/psi_max admissible ({lo:.3f}, {hi:.3f}), a2=0 at {flat:.3f};"
            f" phi=0.1,0.2,0.3,0.36,0.45: {row}"
        )
    print("## bottom: power model with S_m from eq. (finsm)")
    for N in (300, 1000, 4000):
        row = []
        for phi in (0.2, 0.36, 0.45):
            s_ = th.solve_bottom(phi, N=N, model="power")
            d = th.dip(s_)
            row.append(f"S_m={s_.psi.S_m:.3f} p(0)={s_.base_pressure(0.0):.4f} dip={d.has_dip}")
        print(f"  N={N}: {row}")
    print("## lengths")
    for N in (100, 1000, 4000, 1e5):
        print(
            f"  N={N:g}: phi_c small-angle {th.phi_c(N, method='small-angle'):.6f}, exact "
            f"{th.phi_c(N):.6f}; S_m(phi=0.36) {th.S_m(N, 0.36):.4f} (alpha=0.39: "
            f"{th.S_m(N, 0.36, 0.39):.4f})"
        )
    print(f"  N for S_m = 0.8 at phi=0.36: {th.N_for_S_m(0.8, 0.36):.1f}")
    print(f"  smallest N with a root of R = 1 (alpha=1/2): N > 2; phi_c(1.9) = {th.phi_c(1.9)}")


if __name__ == "__main__":
    main()
