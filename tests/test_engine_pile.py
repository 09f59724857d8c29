"""Relaxations: a stack, a grown pile in balance, floors, determinism, resume, capacity."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from engine_helpers import assert_identical, balance, grow

from taichipile.params import GrainModel, Relaxation

ROOT = Path(__file__).resolve().parents[1]


def engine(model, capacity=64, **relax):
    from taichipile.engine import Engine

    return Engine(model, Relaxation(**relax), capacity=capacity)


def test_three_grain_stack_carries_the_weights_above(ti_backend):
    m = GrainModel(floor="rolling")
    eng = engine(m)
    masses = [1.0, 1.96, 1.0]
    radii = [1.0, 1.4, 1.0]
    y = 1.0
    for k in range(3):
        eng.add_grain(0.0, y, radii[k], masses[k])
        y += radii[k] + (radii[k + 1] if k < 2 else 0.0) + 0.01
    rep = eng.relax()
    assert rep.converged and rep.stop_reason == "converged"
    assert rep.max_force < 1e-4 and rep.max_torque < 1e-4
    s = eng.state()
    g = m.g
    assert list(zip(s.contacts.i, s.contacts.j)) == [(0, 1), (1, 2)]
    # force on the lower grain from the upper one = minus the weight above, within
    # the residual allowed on each grain above (tol * m g each)
    tol = 1e-4 * g
    np.testing.assert_allclose(s.contacts.force[1], [0.0, -masses[2] * g], atol=tol * masses[2])
    w12 = masses[1] + masses[2]
    np.testing.assert_allclose(s.contacts.force[0], [0.0, -w12 * g], atol=tol * w12)
    assert list(s.floor.i) == [0]
    np.testing.assert_allclose(s.floor.force[0], [0.0, sum(masses) * g], atol=tol * sum(masses))
    assert np.allclose(s.x[:, 0], 0.0)


@pytest.fixture(scope="module")
def pile30(ti_backend):
    m = GrainModel(floor="fixed")  # exercises fixed grains and their floor reactions
    eng = engine(m, capacity=8)  # grows 8 -> 16 -> 32 on the way
    reps = grow(eng, m, 30, seed=1)
    return m, eng, reps


def test_grown_pile_is_in_balance_from_its_arrays(pile30):
    m, eng, reps = pile30
    assert all(r.converged for r in reps)
    assert eng.capacity >= 30 and eng.n == 30
    assert eng._pcap > 32  # the pair table grew from its initial 4 * 8 too
    s = eng.state()
    assert s.fixed.sum() >= 1
    f, tq = balance(s, m.g, floor_torque=m.floor != "gripping")
    free = ~s.fixed
    w = s.mass * m.g
    tol = Relaxation().tol
    assert np.all(np.linalg.norm(f[free], axis=1) / w[free] < tol * 1.0001)
    assert np.all(np.abs(tq[free]) / (w[free] * s.radius[free]) < tol * 1.0001)
    # the floor carries the whole weight
    M = s.mass.sum()
    assert abs(s.floor.force[:, 1].sum() - M * m.g) < tol * M * m.g
    # every contact respects Coulomb (floor: mu_f, fixed grains excepted)
    c = s.contacts
    nrm = (s.x[c.j] - s.x[c.i]) / np.linalg.norm(s.x[c.j] - s.x[c.i], axis=1)[:, None]
    fn = -(c.force * nrm).sum(axis=1)
    ft = c.force[:, 1] * nrm[:, 0] - c.force[:, 0] * nrm[:, 1]
    np.testing.assert_allclose(fn, m.k_n * c.overlap, rtol=1e-12)
    np.testing.assert_allclose(ft, m.k_t * c.spring, rtol=1e-9, atol=1e-18)
    assert np.all(np.abs(ft) <= m.mu * fn + 1e-9 * m.g)
    # and the sorted, unique, i < j storage
    assert np.all(c.i < c.j)
    keys = c.i * 1000 + c.j
    assert np.all(np.diff(keys) > 0)


def test_engine_forces_match_state_arrays(pile30):
    m, eng, _ = pile30
    s = eng.state()
    F, T = eng.forces()
    f, tq = balance(s, m.g, floor_torque=m.floor != "gripping")
    free = ~s.fixed
    np.testing.assert_allclose(F[free], f[free], atol=1e-15)
    np.testing.assert_allclose(T[free], tq[free], atol=1e-15)


def test_reports_are_honest(pile30):
    _, _, reps = pile30
    for r in reps:
        assert r.stop_reason == "converged" and r.iterations >= 0 and r.rebuilds >= 1
        assert r.max_force < 1e-4 and np.isfinite(r.energy)
    assert sum(r.slips for r in reps) > 0 and sum(r.contacts_made for r in reps) > 0


def test_iteration_cap_is_not_converged(ti_backend):
    m = GrainModel()
    eng = engine(m, max_iter=5)
    eng.add_grain(0.0, 1.0, 1.0, 1.0)
    eng.add_grain(0.3, 3.2, 1.4, 1.96)
    r = eng.relax()
    assert not r.converged and r.stop_reason == "max_iter" and r.iterations == 5
    assert r.max_force > 1e-4


def test_load_state_then_relax_equals_uninterrupted(ti_backend):
    m = GrainModel()
    rng = np.random.default_rng(5)
    a = engine(m)
    grow(a, m, 12, rng=rng)
    saved = a.state()
    rng_state = rng.bit_generator.state
    grow(a, m, 16, start=12, rng=rng)
    b = engine(m, capacity=4)
    b.load_state(saved)
    assert_identical(b.state(), saved)
    rng2 = np.random.default_rng()
    rng2.bit_generator.state = rng_state
    grow(b, m, 16, start=12, rng=rng2)
    assert_identical(a.state(), b.state())


def test_capacity_growth_gives_the_same_pile(ti_backend, pile30):
    m, eng, _ = pile30
    big = engine(m, capacity=256)
    grow(big, m, 30, seed=1)
    assert_identical(big.state(), eng.state())


def test_cells_grow_for_a_wide_domain(ti_backend):
    m = GrainModel(floor="rolling")
    eng = engine(m)
    eng.add_grain(-4000.0, 0.99, 1.0, 1.0)
    eng.add_grain(4000.0, 0.99, 1.0, 1.0)
    eng.add_grain(4000.0, 3.0, 1.0, 1.0)
    r = eng.relax()
    assert r.converged
    s = eng.state()
    assert len(s.contacts) == 1 and len(s.floor) == 2
    assert eng._ccap > 2500  # 8000 / 3.2 cells across: the cell list grew


@pytest.mark.parametrize("floor", ["rolling", "gripping", "fixed"])
def test_each_floor_reading_grows_a_pile(ti_backend, floor):
    m = GrainModel(floor=floor)
    eng = engine(m)
    reps = grow(eng, m, 15, seed=2)
    assert all(r.converged for r in reps)
    s = eng.state()
    if floor == "fixed":
        assert s.fixed.any()
        assert np.all(s.floor.spring[s.fixed[s.floor.i]] == 0.0)
    else:
        assert not s.fixed.any()
    f, tq = balance(s, m.g, floor_torque=floor != "gripping")
    free = ~s.fixed
    w = s.mass * m.g
    assert np.all(np.linalg.norm(f[free], axis=1) / w[free] < 1.0001e-4)
    assert np.all(np.abs(tq[free]) / (w[free] * s.radius[free]) < 1.0001e-4)
    assert abs(s.floor.force[:, 1].sum() / (s.mass.sum() * m.g) - 1) < 1e-4


DET_SCRIPT = """
import hashlib, sys
sys.path.insert(0, {tests!r}); sys.path.insert(0, {root!r})
from taichipile.engine import Engine, init
from taichipile.params import GrainModel, Relaxation
from engine_helpers import grow, state_arrays
init(threads=int(sys.argv[1]))
m = GrainModel()
eng = Engine(m, Relaxation(), capacity=8)
grow(eng, m, 20, seed=3)
h = hashlib.sha256()
for k, v in sorted(state_arrays(eng.state()).items()):
    h.update(k.encode()); h.update(v.tobytes())
print(h.hexdigest())
"""


def test_bit_identical_with_one_and_two_threads():
    code = DET_SCRIPT.format(tests=str(ROOT / "tests"), root=str(ROOT))
    env = dict(os.environ)
    out = []
    for threads in (1, 2):
        p = subprocess.run(
            [sys.executable, "-c", code, str(threads)],
            capture_output=True, text=True, env=env, timeout=300, cwd=ROOT,
        )  # fmt: skip
        assert p.returncode == 0, p.stderr[-2000:]
        out.append(p.stdout.strip().splitlines()[-1])
    assert out[0] == out[1]


def test_import_does_not_start_taichi():
    code = (
        f"import sys; sys.path.insert(0, {str(ROOT)!r}); import taichipile, taichipile.engine; "
        "print('taichi' in sys.modules)"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "False"


def test_cuda_request_without_gpu_is_reported():
    code = (
        f"import sys; sys.path.insert(0, {str(ROOT)!r})\n"
        "from taichipile.engine import init, BackendError\n"
        "try:\n    print('started', init(arch='cuda'))\n"
        "except BackendError as e:\n    print('error', e.requested, e.started)\n"
    )
    p = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120
    )
    assert p.returncode == 0, p.stderr[-2000:]
    last = p.stdout.strip().splitlines()[-1]
    if last.startswith("started"):
        assert last == "started cuda"  # a machine with a GPU
    else:
        assert last == "error cuda x64"


def test_bad_arch_is_refused():
    from taichipile.engine import BackendError, init

    with pytest.raises(BackendError, match="arch='gpu' is invalid"):
        init(arch="gpu")


def test_cg_grows_a_pile_in_balance(ti_backend):
    m = GrainModel()
    eng = engine(m, solver="cg")
    reps = grow(eng, m, 12, seed=4)
    assert all(r.converged for r in reps)
    s = eng.state()
    f, tq = balance(s, m.g, floor_torque=m.floor != "gripping")
    free = ~s.fixed
    w = s.mass * m.g
    assert np.all(np.linalg.norm(f[free], axis=1) / w[free] < 1.0001e-4)
    assert np.all(np.abs(tq[free]) / (w[free] * s.radius[free]) < 1.0001e-4)
    c = s.contacts
    nrm = (s.x[c.j] - s.x[c.i]) / np.linalg.norm(s.x[c.j] - s.x[c.i], axis=1)[:, None]
    fn = -(c.force * nrm).sum(axis=1)
    ft = c.force[:, 1] * nrm[:, 0] - c.force[:, 0] * nrm[:, 1]
    assert np.all(np.abs(ft) <= m.mu * fn + 1e-9 * m.g)


def test_cg_three_grain_stack(ti_backend):
    m = GrainModel(floor="rolling")
    eng = engine(m, solver="cg")
    for y in (1.0, 3.01, 5.02):
        eng.add_grain(0.0, y, 1.0, 1.0)
    r = eng.relax()
    assert r.converged and r.iterations > 0
    s = eng.state()
    np.testing.assert_allclose(s.floor.force[0], [0.0, 3 * m.g], atol=3e-4 * m.g)


def test_stop_status_names_and_kernel_ints_come_from_one_enum(ti_backend):
    from taichipile.engine import STOP_REASONS, Engine, laws
    from taichipile.engine.types import Status

    assert STOP_REASONS == ("converged", "max_iter", "stalled", "dt_min")
    assert [laws.ST_RUNNING, laws.ST_CONVERGED, laws.ST_MAXIT, laws.ST_STALLED] == [0, 1, 2, 3]
    assert (laws.ST_DTMIN, laws.ST_NAN) == (Status.DT_MIN, Status.NAN)
    eng = Engine(GrainModel(), Relaxation(max_iter=3), capacity=4)
    eng.add_grain(0.0, 5.0, 1.0, 1.0)  # falling: stopped by max_iter
    rep = eng.relax()
    assert rep.stop_reason == "max_iter" and not rep.converged and rep.iterations == 3
