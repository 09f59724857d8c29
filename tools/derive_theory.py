"""Development-time derivations for taichipile.theory (needs sympy; the library never imports it).

Run:  python3 tools/derive_theory.py            (prints every check)
      python3 tools/derive_theory.py --write    (also regenerates theory/_closed_forms.py;
                                                 run ruff format on it afterwards)

What it derives and checks, section by section of the paper:

1. eqs. (final) from (equil) + (scale); the matrices A, D of eq. (odemat), B = A^-1 D of eq. (ode2)
   and det A;
2. the commutator [B(S), B(S')];
3. the linear surface solution and Y at the surface for any Psi(1);
4. the centre series (eqs. st1, st2, st3, st0) to S^6 in s_zz, S^7 in s_xz, S^8 in s_xx, with
   Psi = alpha S - beta S^3 + gamma S^5 - delta S^7, and the paper's printed forms against them;
5. the local exponents of the homogeneous system at the axis;
6. the expansion at the edge S = 1 when Psi(1) = 0 (bottom model);
7. the quartic bottom model: the largest S_m a positive, single-humped quartic can have.
"""

from __future__ import annotations

import sys
from pathlib import Path

import sympy as sp

S, t, phi = sp.symbols("S t phi", positive=True)
al, be, ga, de, M = sp.symbols("alpha beta gamma delta M")


def section(title: str) -> None:
    print("\n" + "=" * 78 + "\n" + title + "\n" + "=" * 78)


# ---------------------------------------------------------------------------------------------
section("1. scaled equations, A, D, B, det A")
x, z, g = sp.symbols("x z g", positive=True)
sxx, sxz, szz = (sp.Function(n) for n in ("sxx", "sxz", "szz"))
Sv = x * t / z
eq1 = sp.diff(g * z * sxx(Sv), x) + sp.diff(g * z * sxz(Sv), z)
eq2 = sp.diff(g * z * sxz(Sv), x) + sp.diff(g * z * szz(Sv), z) - g
# replace x by S z / t and divide by g
u = sp.Symbol("u")
e1 = sp.simplify((eq1 / g).subs(x, u * z / t))
e2 = sp.simplify((eq2 / g).subs(x, u * z / t))
print("eq (final a):", sp.simplify(e1))
print("eq (final b):", sp.simplify(e2))

Psi = sp.Function("Psi")(S)
c = sp.cot(2 * Psi)
w, v = sp.Function("w")(S), sp.Function("v")(S)  # w = s_xz, v = s_zz here
s_xx = v - 2 * c * w
f1 = t * sp.diff(s_xx, S) + w - S * sp.diff(w, S)
f2 = t * sp.diff(w, S) + v - S * sp.diff(v, S) - 1
# collect A s' + D s = (0, 1)
dw, dv = sp.symbols("dw dv")
F1 = sp.expand(f1.subs({sp.diff(w, S): dw, sp.diff(v, S): dv}))
F2 = sp.expand(f2.subs({sp.diff(w, S): dw, sp.diff(v, S): dv}))
A = sp.Matrix([[F1.coeff(dw), F1.coeff(dv)], [F2.coeff(dw), F2.coeff(dv)]])
rest1 = sp.simplify(F1 - A[0, 0] * dw - A[0, 1] * dv)
rest2 = sp.simplify(F2 - A[1, 0] * dw - A[1, 1] * dv)
D = sp.Matrix([[sp.simplify(rest1.coeff(w)), rest1.coeff(v)], [rest2.coeff(w), rest2.coeff(v)]])
A = sp.simplify(A)
print("A =", A)
print("D =", D, " (inhomogeneity:", sp.simplify(rest2 - D[1, 0] * w - D[1, 1] * v), ")")
A_paper = sp.Matrix([[-(2 * t * c + S), t], [t, -S]])
D_paper = sp.Matrix([[1 + 4 * t * sp.diff(Psi, S) / sp.sin(2 * Psi) ** 2, 0], [0, 1]])
print("A - A_paper =", sp.simplify(A - A_paper), "  D - D_paper =", sp.simplify(D - D_paper))
detA = sp.simplify(A.det())
print(
    "det A =",
    detA,
    "  paper: S(2t cot 2Psi + S) - t^2, difference:",
    sp.simplify(detA - (S * (2 * t * c + S) - t**2)),
)
B = sp.simplify(A.inv() * D)
dd = D[0, 0]
B_paper = -sp.Matrix([[S * dd, t], [t * dd, 2 * t * c + S]]) / detA
print("B - B_paper =", sp.simplify(B - B_paper))

# ---------------------------------------------------------------------------------------------
section("2. commutator [B(S1), B(S2)]")
a1, a2, d1, d2, e_1, e_2, l1, l2 = sp.symbols("a1 a2 d1 d2 e1 e2 l1 l2")
X = l1 * sp.Matrix([[a1, t], [t * d1, e_1]])
Y = l2 * sp.Matrix([[a2, t], [t * d2, e_2]])
print("[B1,B2] =", sp.simplify(X * Y - Y * X).applyfunc(sp.factor))
print("-> the (1,1) entry is l1 l2 t^2 (d2 - d1): zero only if D11 is the same at S1 and S2;")
print("   D11 = 1 + 4 t Psi'/sin^2(2 Psi) ~ t/(alpha S^2) at the axis, so B never commutes.")

# ---------------------------------------------------------------------------------------------
section("3. linear surface solution, Y at the surface")
p, q, c1 = sp.symbols("p q c1")
# s_xz = p (1-S), s_zz = q (1-S), s_xx = (q - 2 c1 p)(1-S) to first order
r = q - 2 * c1 * p
solpq = sp.solve([-t * p + q - 1, -t * r + p], [p, q], dict=True)[0]
print(
    "p = s_xz slope =",
    sp.factor(solpq[p]),
    "  q = s_zz slope =",
    sp.factor(solpq[q]),
    "  r = s_xx slope =",
    sp.factor(r.subs(solpq)),
)
P_ = (solpq[q] + r.subs(solpq)) / 2
R2_ = (solpq[q] - r.subs(solpq)) ** 2 / 4 + solpq[p] ** 2
Y2s = sp.simplify(R2_ / P_**2)
print("Y^2 sin^2(phi) at S=1 =", sp.factor(Y2s))
ps1 = sp.Symbol("Psi1")
Y2phi = sp.simplify((Y2s.subs(c1, sp.cot(2 * ps1)).subs(t, sp.tan(phi))) / sp.sin(phi) ** 2)
check = sp.simplify(sp.trigsimp(Y2phi * sp.sin(2 * ps1 + phi) ** 2))
print("Y^2(1) * sin^2(2 Psi1 + phi) =", check, " -> Y(1) = 1/|sin(2 Psi(1) + phi)| >= 1")

# ---------------------------------------------------------------------------------------------
section("4. centre series")
NZ = 4  # s_zz to S^6
psi_ser = al * S - be * S**3 + ga * S**5 - de * S**7
a = sp.symbols("a1 a3 a5 a7 a9")  # s_xz odd
b = sp.symbols("b0 b2 b4 b6 b8")  # s_zz even
cc = sp.symbols("c0 c2 c4 c6 c8")  # s_xx even
sxz_s = sum(a[k] * S ** (2 * k + 1) for k in range(5))
szz_s = sum(b[k] * S ** (2 * k) for k in range(5))
sxx_s = sum(cc[k] * S ** (2 * k) for k in range(5))
order = 9
E1 = sp.expand(t * sp.diff(sxx_s, S) + sxz_s - S * sp.diff(sxz_s, S))
E2 = sp.expand(t * sp.diff(sxz_s, S) + szz_s - S * sp.diff(szz_s, S) - 1)
# constit multiplied through: (s_zz - s_xx) sin(2 Psi) - 2 cos(2 Psi) s_xz = 0
E3 = sp.expand(
    sp.series(
        (szz_s - sxx_s) * sp.sin(2 * psi_ser) - 2 * sp.cos(2 * psi_ser) * sxz_s, S, 0, order
    ).removeO()
)
eqs = []
for k in range(order):
    for E in (E1, E2, E3):
        co = E.coeff(S, k)
        if co != 0:
            eqs.append(co)
unknowns = list(a[:4]) + list(b[1:4]) + list(cc[:5])
sol = sp.solve(eqs, unknowns, dict=True)
assert len(sol) == 1, sol
sol = sol[0]
sol = {k: sp.factor(vv.subs(b[0], 1 - M)) for k, vv in sol.items()}
names = {
    a[0]: "s_xz1",
    a[1]: "s_xz3",
    a[2]: "s_xz5",
    a[3]: "s_xz7",
    b[1]: "s_zz2",
    b[2]: "s_zz4",
    b[3]: "s_zz6",
    cc[0]: "s_xx0",
    cc[1]: "s_xx2",
    cc[2]: "s_xx4",
    cc[3]: "s_xx6",
    cc[4]: "s_xx8",
}
for k in unknowns:
    print(f"{names[k]} =", sol[k])

# the paper's printed forms (eq. st0)
Kp = (
    -4 * al**4 * (5 + 8 * t * al * (-2 + t * al))
    + 15 * al * (1 + 8 * t * al * (-1 + t * al)) * be
    + 90 * t**2 * be**2
    + 30 * t * ga * (1 - 3 * t * al)
)
paper = {
    "s_xz1": M / t,
    "s_xx0": 1 - M * (1 + 1 / (al * t)),
    "s_zz2": M * (4 * al**3 - 3 * be) / (al * (1 - 3 * t * al)),
    "s_xz3": M * (4 * al**3 - 3 * be) / (3 * t * al * (1 - 3 * t * al)),
    "s_xx2": 0,
    "s_zz4": M * Kp / (6 * t * al * (-1 + 3 * t * al) * (-3 + 5 * t * al)),
    "s_xz5": M * Kp / (10 * t**2 * al * (-1 + 3 * t * al) * (-3 + 5 * t * al)),
    "s_xx4": M * (4 * al**3 - 3 * be) / (6 * t**2 * al * (1 - 3 * t * al)),
    "s_zz6": 0,
    "s_xx6": M * Kp / (15 * t**3 * al * (-1 + 3 * t * al) * (-3 + 5 * t * al)),
}
print("\nthe paper's eq. (st0) against the derivation (difference, 0 = printed form correct):")
inv = {vv: k for k, vv in names.items()}
for nm, pv in paper.items():
    diff = sp.factor(sp.simplify(sol[inv[nm]] - pv))
    print(f"  {nm}: {'correct' if diff == 0 else 'WRONG, derived - printed = ' + str(diff)}")
# the st2 line 's_xz7 = 0' : derived s_xz7 at delta = 0
print("  s_xz7 (st2 prints 0):", sp.factor(sol[a[3]].subs(de, 0)))
# the numerator of s_zz4 in the printed form versus the derived one
num_der = sp.factor(
    sp.simplify(sol[b[2]] * 6 * t * al**3 * (1 - 3 * t * al) * (3 - 5 * t * al) / M)
)
print("  derived s_zz4 * 6 t alpha^3 (1-3t alpha)(3-5t alpha)/M =", sp.expand(num_der))
print("  printed numerator (times alpha^2 to compare) =", sp.expand(Kp * al**2))

# the paper's eq. (st3): s_xx_k written through s_zz_k and the s_xz; the printed lines
f_cot = sp.series(2 * sp.cot(2 * psi_ser), S, 0, 7).removeO()
fk = {k: sp.expand(f_cot).coeff(S, k) for k in (-1, 1, 3, 5)}
print("\n2 cot(2 Psi) Laurent coefficients:", {k: sp.factor(vv) for k, vv in fk.items()})
A1_, A3_, A5_, A7_ = a[0], a[1], a[2], a[3]
st3_printed_xx6 = (
    b[3]
    + 128 * al**5 * A1_ / 945
    - be**3 * A1_ / al**4
    - 16 * al**2 * be * A1_ / 15
    + 4 * ga * A1_ / 3
    + 2 * be * ga * A1_ / al**3
    - be**2 * A3_ / al**3
    + 16 * al**3 * A3_ / 45
    - 4 * be * A3_ / 3
    + ga * A3_ / al**2
    - be * A5_ / al**2
    + 4 * al * A5_ / 3
)
true_xx6 = b[3] - (fk[-1] * A7_ + fk[1] * A5_ + fk[3] * A3_ + fk[5] * A1_)
print("st3 s_xx6: true - printed =", sp.factor(sp.expand(true_xx6 - st3_printed_xx6)))
true_xx4 = b[2] - (fk[-1] * A5_ + fk[1] * A3_ + fk[3] * A1_)
st3_printed_xx4 = (
    b[2]
    - A5_ / al
    + 4 * al * A3_ / 3
    - be * A3_ / al**2
    + 16 * al**3 * A1_ / 45
    - 4 * be * A1_ / 3
    - be**2 * A1_ / al**3
    + ga * A1_ / al**2
)
print("st3 s_xx4: true - printed =", sp.factor(sp.expand(true_xx4 - st3_printed_xx4)))
true_xx2 = b[1] - (fk[-1] * A3_ + fk[1] * A1_)
st3_printed_xx2 = b[1] - A3_ / al + 4 * al * A1_ / 3 - be * A1_ / al**2
print("st3 s_xx2: true - printed =", sp.factor(sp.expand(true_xx2 - st3_printed_xx2)))
true_xx0 = b[0] - fk[-1] * A1_
print("st3 s_xx0: true - printed =", sp.factor(sp.expand(true_xx0 - (b[0] - A1_ / al))))


# denominators
print("\ndenominators of the s_zz coefficients:")
for k in (1, 2, 3):
    print(f"  s_zz{2 * k}:", sp.factor(sp.denom(sp.together(sol[b[k]]))))

# ---------------------------------------------------------------------------------------------
section("5. local exponents at the axis")
kap = sp.Symbol("kappa")
m = sp.Symbol("m")
# leading homogeneous system near S = 0, k = 1/(1 - alpha t):
# u' = k (u/S + alpha v), v' = k (t u/S^2 + v/S)
k_ = 1 / (1 - al * t)
Mloc = sp.Matrix([[m + 1 - k_, -k_ * al], [-k_ * t, m - k_]])
print(
    "indicial equation:",
    sp.factor(sp.simplify(Mloc.det())),
    "= 0 ->",
    sp.solve(sp.simplify(Mloc.det()), m),
)
print("  second exponent m2 = (1 + alpha t)/(1 - alpha t); m2 = n even <=> alpha t = (n-1)/(n+1)")

# ---------------------------------------------------------------------------------------------
section("6. edge expansion for Psi(1) = 0 (eps = 1 - S)")
eps = sp.Symbol("epsilon", positive=True)
n_e = 4
pp = sp.symbols(f"p1:{n_e + 2}")  # Psi = p1 eps + p2 eps^2 + ...
psi_e = sum(pp[k - 1] * eps**k for k in range(1, n_e + 2))
A_ = sp.symbols(f"A1:{n_e + 1}")  # s_xz = sum_k A_k eps^k
B_ = sp.symbols(f"B1:{n_e + 1}")  # s_zz
C_ = sp.symbols(f"C1:{n_e + 1}")  # s_xx; s_xx(1) = 0: traction-free edge
sxz_e = sum(A_[k - 1] * eps**k for k in range(1, n_e + 1))
szz_e = sum(B_[k - 1] * eps**k for k in range(1, n_e + 1))
sxx_e = sum(C_[k - 1] * eps**k for k in range(1, n_e + 1))
Se = 1 - eps


def d_(f):
    return -sp.diff(f, eps)  # d/dS


G1 = sp.expand(t * d_(sxx_e) + sxz_e - Se * d_(sxz_e))
G2 = sp.expand(t * d_(sxz_e) + szz_e - Se * d_(szz_e) - 1)
G3 = sp.expand(
    sp.series(
        (szz_e - sxx_e) * sp.sin(2 * psi_e) - 2 * sp.cos(2 * psi_e) * sxz_e, eps, 0, n_e + 2
    ).removeO()
)
eqs = [G1.coeff(eps, k) for k in range(n_e)] + [G2.coeff(eps, k) for k in range(n_e)]
eqs += [G3.coeff(eps, k) for k in range(1, n_e + 1)]
unk = list(A_) + list(B_) + list(C_)
sole = sp.solve(eqs, unk, dict=True)
print("number of solutions:", len(sole), "(unique: the traction-free edge fixes the solution)")
for k_name in unk:
    print(f"  {k_name} =", sp.factor(sole[0][k_name]))
print("  Psi = p1 eps + p2 eps^2 + ..., p1 = -Psi'(1), p2 = Psi''(1)/2, p3 = -Psi'''(1)/6")
print("  the homogeneous system at the edge: eps*B -> [[1, 0], [t, 0]], exponents 0 and 1;")
print("  the exponent-1 mode has s_xz ~ eps and s_xx(1) = -A1/p1 != 0, which the traction-free")
print("  edge forbids.")

# ---------------------------------------------------------------------------------------------
section("7. quartic bottom model: largest S_m")
rr, Sm = sp.symbols("r S_m", positive=True)
# at the boundary of the admissible set Psi' = 4 e4 (S - S_m)(S - r)^2 and Psi(1) = Psi(0) = 0
cond = sp.integrate((S - Sm) * (S - rr) ** 2, (S, 0, 1))
Sm_r = sp.solve(cond, Sm)[0]
crit = sp.solve(sp.diff(Sm_r, rr), rr)
print("S_m(r) =", sp.simplify(Sm_r), " stationary at r =", crit)
for cr in crit:
    print("  S_m =", sp.nsimplify(sp.simplify(Sm_r.subs(rr, cr))), "=", sp.N(Sm_r.subs(rr, cr)))

# ---------------------------------------------------------------------------------------------
if "--write" in sys.argv:
    out = Path(__file__).resolve().parents[1] / "taichipile" / "theory" / "_closed_forms.py"
    lines = [
        '"""Closed forms of the centre series and of the edge expansion.',
        "",
        "GENERATED by tools/derive_theory.py --write; do not edit by hand.",
        "Psi = alpha S - beta S^3 + gamma S^5 - delta S^7 + ..., M = 1 - s_zz(0), t = tan(phi).",
        'A vanishing denominator (a resonance) raises ZeroDivisionError for Python floats."""',
        "",
        "# ruff: noqa: E501",
        "",
        "",
        "def closed_forms(",
        "    t: float, alpha: float, beta: float, gamma: float, delta: float, M: float",
        ") -> dict[str, float]:",
        '    """All coefficients of s_xz (S^1..S^7), s_zz (S^0..S^6), s_xx (S^0..S^8)."""',
        "    out: dict[str, float] = {}",
        '    out["s_zz0"] = 1.0 - M',
    ]
    order_names = [
        "s_xz1",
        "s_xz3",
        "s_xz5",
        "s_xz7",
        "s_zz2",
        "s_zz4",
        "s_zz6",
        "s_xx0",
        "s_xx2",
        "s_xx4",
        "s_xx6",
        "s_xx8",
    ]
    for nm in order_names:
        expr = sol[inv[nm]]
        code = sp.pycode(expr).replace("math.", "")
        lines.append(f'    out["{nm}"] = {code}')
    lines.append("    return out")
    lines += [
        "",
        "",
        "def edge_forms(t: float, p1: float, p2: float, p3: float) -> dict[str, list[float]]:",
        '    """Edge expansion when Psi(1) = 0: s = sum_k coef[k-1] eps^k, eps = 1 - S,',
        '    Psi = p1 eps + p2 eps^2 + p3 eps^3 + ...; traction-free edge (s_xx(1) = 0)."""',
        "    return {",
    ]
    for key, sym in (("s_xz", A_), ("s_zz", B_), ("s_xx", C_)):
        items = ", ".join(sp.pycode(sp.factor(sole[0][k_])) for k_ in sym)
        lines.append(f'        "{key}": [{items}],')
    lines += ["    }"]
    out.write_text("\n".join(lines) + "\n")
    print("wrote", out)
