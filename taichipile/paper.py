"""The numbers the paper quotes, in one place: value, the text as printed (its precision),
the system size it refers to and where in the paper it stands.

Hentschel, Jaiswal, Mondal, Procaccia, Zylberg, "The sandpile revisited"
(``../shared/paper/sandpile-revisited.tex``). A comparison at another N carries the
paper's law to that N (:func:`tan_phi`), never the bare number.

>>> round(tan_phi(1.0, 3000), 4)  # eq. (pade) at mu = 1, N = 3000
0.3779
>>> round(tan_phi(1.0, 1000), 4)  # the same law carried to N = 1000 by N^-0.12
0.4312
"""

from __future__ import annotations

import math
from dataclasses import dataclass


def printed_precision(text: str) -> float:
    """Half a unit of a printed number's last digit: the paper's precision, the one rule
    for every number it quotes.

    >>> printed_precision("2.5"), printed_precision("24"), printed_precision("≈ 0.12")
    (0.05, 0.5, 0.005)
    """
    t = text.strip().lstrip("~\u2248").strip().rstrip("\u00b0")
    return 0.5 * 10 ** -len(t.split(".")[1]) if "." in t else 0.5


@dataclass(frozen=True)
class Quoted:
    """One number of the paper: ``value``, ``text`` as printed, the ``n`` it is quoted at
    (None where the paper does not say), and ``source`` (where it is)."""

    value: float
    text: str
    source: str
    n: int | None = None

    @property
    def precision(self) -> float:
        """Half a unit of the printed number's last digit ('2.5' -> 0.05, '24' -> 0.5)."""
        return printed_precision(self.text)


PADE_N = 3000  # fig. tanphi (upper panel): "for a given system size N = 3000"
C1 = Quoted(2.5, "2.5", "text before eq. (pade): tan phi ~ C1 mu, C1 ~ 2.5", PADE_N)
PHI_MAX_DEG = Quoted(24.0, "24", "text before eq. (pade): phi_max ~ 24 degrees", PADE_N)
N_EXPONENT = Quoted(0.12, "0.12", "text after fig. tanphi: tan phi decreases like N^-0.12")
PHI_STRESS_MU1 = Quoted(
    0.36, "0.36", "section 'breaking of scaling': mu = 1 and phi ~ 0.36 = pi/8.73 (N not given)"
)
PSI_CENTRE = (
    Quoted(1.64052, "1.64052", "eq. (psifit2): alpha of Psi near the centre"),
    Quoted(2.77268, "2.77268", "eq. (psifit2): beta"),
    Quoted(3.872, "3.872", "eq. (psifit2): gamma"),
)
#: the angle at which the paper uses its centre fit: "t = pi/9.0, which corresponds to the
#: angle of repose" (text before fig. psifit2)
PSI_CENTRE_PHI = math.pi / 9
TANH_BETA = Quoted(3.0, "3", "eq. (psifit): beta of the tanh closure")
ROUGHNESS_ALPHA_SMALL_MU = Quoted(0.5, "0.5", "section on roughness: alpha ~ 0.5 at small mu")
ROUGHNESS_ALPHA_MU1 = Quoted(0.39, "0.39", "section on roughness: alpha ~ 0.39 at mu = 1")
#: where each roughness number applies: the paper gives 0.5 as the small-mu limit ("tending
#: to 0.5 for small mu", its fig. WandL extrapolating to 1/2 as mu -> 0) and 0.39 "for
#: mu = 1"; between them alpha falls with mu and the paper prints no number
ROUGHNESS_SMALL_MU_MAX = 0.05
ROUGHNESS_MU1_MIN = 1.0


def roughness_alpha(mu: float) -> Quoted | None:
    """The paper's roughness exponent alpha of eq. (kpz) at friction ``mu``: 0.5 for
    mu <= ROUGHNESS_SMALL_MU_MAX, 0.39 for mu >= ROUGHNESS_MU1_MIN, None between (no
    number to compare with). One rule for every measurement of alpha.

    >>> roughness_alpha(0.01).text, roughness_alpha(1.0).text, roughness_alpha(0.1)
    ('0.5', '0.39', None)
    """
    if mu >= ROUGHNESS_MU1_MIN:
        return ROUGHNESS_ALPHA_MU1
    return ROUGHNESS_ALPHA_SMALL_MU if mu <= ROUGHNESS_SMALL_MU_MAX else None


BASE_PRESSURE_N = 4000  # figs. basep, Nc, muf
STRESS_ENSEMBLES = {
    0.01: 718,
    0.1: 1123,
    1.0: 555,
}  # realizations, section "Results of simulations"
#: the deepest plaquette row of each stress ensemble, depth z below the apex [lambda]
STRESS_DEEPEST_Z = {
    0.01: Quoted(8.28, "8.28", "caption of fig. psilines, upper panel (mu = 0.01): red"),
    0.1: Quoted(23.42, "23.42", "caption of fig. psilines, middle panel (mu = 0.1): red"),
    1.0: Quoted(
        32.35, "32.35", "captions of figs. psilines, lower panel, and simsol (mu = 1): red"
    ),
}
#: every row depth the captions list (fig. psilines; fig. simsol repeats the mu = 1 rows)
STRESS_ROW_Z = {
    0.01: (8.28, 5.88, 3.48),
    0.1: (23.42, 18.62, 13.82, 9.02, 4.22),
    1.0: (32.35, 27.55, 22.75, 17.95, 13.15, 8.35),
}
S_M = Quoted(0.8, "0.8", "text after eq. (finsm): with N of the order of 1000, S_m ~ 0.8", 1000)
DIP_N_MU1 = 500  # text after fig. basep: "for mu = 1 we see pressure dip even for ... N = 500"
MU_FLOOR_VALUES = (1.0, 2.0, 4.0)  # fig. muf: mu_f = 1.0, 2.0, 4.0 at mu = 1, N = 4000
FORCECHAINS_N, FORCECHAINS_MU = 600, 0.35  # caption of fig. forcechains
#: the paper's figure labels in the order it shows them (the report lists its figures so)
FIGURE_ORDER = (
    "sandpiles",
    "tanphi",
    "forcechains",
    "basep",
    "Nc",
    "muf",
    "psidir",
    "fit",
    "numsol",
    "stab",
    "simsol",
    "psilines",
    "psifit2",
    "szzxxfig",
    "WandL",
    "half",
    "dip",
)


def psi_centre_fit() -> dict[str, float]:
    """The paper's centre fit of eq. (psiex) as keyword arguments (alpha, beta, gamma)."""
    return dict(zip(("alpha", "beta", "gamma"), (q.value for q in PSI_CENTRE)))


def pade_tan(mu: float, c1: float = C1.value, phi_max_deg: float = PHI_MAX_DEG.value) -> float:
    """Eq. (pade) at N = 3000 with the paper's numbers: tan phi = C1 mu / (1 + C2 mu),
    C1 / C2 = tan phi_max (the law itself is :func:`taichipile.theory.pade_tanphi`)."""
    from .theory.lengths import pade_C2, pade_tanphi  # the formula's one home

    return float(pade_tanphi(mu, c1, pade_C2(c1, math.radians(phi_max_deg))))


def tan_phi(mu: float, n: float, exponent: float = N_EXPONENT.value) -> float:
    """The paper's tan(phi) at friction ``mu`` and size ``n``: eq. (pade) at N = 3000
    carried to ``n`` by its N^-0.12."""
    return pade_tan(mu) * (n / PADE_N) ** (-exponent)


def tan_phi_precision(mu: float, n: float) -> float:
    """How far :func:`tan_phi` moves within the printed precision of C1, phi_max and the
    exponent (added in quadrature): the paper's own uncertainty at this mu and n."""
    base = tan_phi(mu, n)
    d_c1 = pade_tan(mu, C1.value + C1.precision) - pade_tan(mu)
    d_pm = pade_tan(mu, phi_max_deg=PHI_MAX_DEG.value + PHI_MAX_DEG.precision) - pade_tan(mu)
    scale = (n / PADE_N) ** (-N_EXPONENT.value)
    d_x = tan_phi(mu, n, N_EXPONENT.value + N_EXPONENT.precision) - base
    return math.sqrt((d_c1 * scale) ** 2 + (d_pm * scale) ** 2 + d_x**2)
