"""The same parameters and seed give the same recording, on this machine and across
machines of one kind (taichipile.provenance says why they should on any x86-64).

The committed reference (recordings/reference_n300_mu1.h5) is regrown from its own stored
parameters: bit for bit where this machine is of the kind that grew it (same CPU model,
instruction-set level, taichi, numpy and arithmetic), otherwise its statistics, with a
warning that the bits are not comparable here.
"""

import warnings
from pathlib import Path

import numpy as np
import pytest
from recording_helpers import assert_same_recording

import taichipile as tp
from taichipile import analysis as an
from taichipile.engine import backend
from taichipile.provenance import isa_level, machine_kind, provenance, same_kind

REFERENCE = Path(__file__).resolve().parents[1] / "recordings" / "reference_n300_mu1.h5"


def test_taichi_rounds_every_operation_as_ieee_says(ti_backend):
    """With fast_math off, a kernel's a*b + c*a - b/c equals numpy's (each operation
    rounded in program order) bit for bit; fused multiply-adds or a reciprocal would not."""
    import taichi as ti

    @ti.kernel
    def mixed(a: ti.types.ndarray(), b: ti.types.ndarray(), c: ti.types.ndarray(),
              out: ti.types.ndarray()):  # fmt: skip
        for i in range(a.shape[0]):
            out[i] = a[i] * b[i] + c[i] * a[i] - b[i] / c[i]

    rng = np.random.default_rng(7)
    a, b, c = rng.random(20000), rng.random(20000), rng.random(20000) + 0.5
    out = np.zeros_like(a)
    mixed(a, b, c, out)
    assert backend.arithmetic() == "ieee754-strict"
    np.testing.assert_array_equal(out, a * b + c * a - b / c)


def test_machine_kind_is_recorded():
    kind = machine_kind()
    assert set(kind) == {"machine", "cpu_vendor", "cpu_model", "isa"}
    assert all(isinstance(v, str) and v for v in kind.values())
    flags = {"avx512f", "avx512bw", "avx512cd", "avx512dq", "avx512vl"}
    assert isa_level(flags) == "x86-64"  # v4 needs v2 and v3 too
    v3 = {"cx16", "lahf_lm", "popcnt", "sse4_1", "sse4_2", "ssse3", "avx", "avx2", "bmi1"}
    v3 |= {"bmi2", "f16c", "fma", "movbe", "xsave"}
    assert isa_level(v3) == "x86-64-v3" and isa_level(v3 | flags) == "x86-64-v4"
    here = provenance("ieee754-strict")
    assert same_kind(here, dict(here))
    assert not same_kind(here, {**here, "cpu_model": "another"})
    assert not same_kind({**here, "arithmetic": None}, {**here, "arithmetic": None})


def _statistics(pile: tp.Pile) -> dict[str, float]:
    return {
        "contacts per grain": len(pile.contacts.i) / pile.n,
        "floor grains": float(len(pile.floor.i)),
        "median iterations": float(np.median(pile.log["iterations"])),
    }


@pytest.mark.slow
def test_reference_regrows_from_its_stored_parameters(ti_backend, tmp_path):
    ref = tp.load(REFERENCE)
    assert ref.versions.get("arithmetic") == "ieee754-strict", "regrow the reference"
    out = tmp_path / "regrown.h5"
    pile = tp.grow(ref.params, recording=out)
    here = tp.load(out).versions
    if same_kind(ref.versions, here):
        assert_same_recording(REFERENCE, out)
        return
    keys = ("cpu_model", "isa", "taichi", "numpy")
    warnings.warn(
        "bits not comparable: the reference was grown on "
        + ", ".join(str(ref.versions.get(k)) for k in keys)
        + "; this machine is "
        + ", ".join(str(here.get(k)) for k in keys)
        + " (statistics compared instead)",
        stacklevel=1,
    )
    # another realisation of the same ensemble: what does not depend on the realisation
    assert pile.n == ref.n and pile.log["converged"].all()
    mine, theirs = _statistics(pile), _statistics(ref)
    assert mine["contacts per grain"] == pytest.approx(theirs["contacts per grain"], rel=0.1)
    assert mine["floor grains"] == pytest.approx(theirs["floor grains"], rel=0.3)
    assert mine["median iterations"] == pytest.approx(theirs["median iterations"], rel=0.5)
    assert 0.2 < np.tan(an.angle_of_repose(pile).value) < ref.params.model.mu
