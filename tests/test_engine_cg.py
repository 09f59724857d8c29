"""CG's line searches, its kept commits and its counters (issue 23)."""

from __future__ import annotations

import numpy as np
import pytest
from engine_helpers import balance, grow

from taichipile.params import GrainModel, Relaxation

#: the CG before issue 23 (every setting), and this round's 'cg-continued' protocol
LEGACY = {"cg_line_search": "regula", "cg_slip_restart": "always", "cg_restart": 50}
NEW = {"cg_slip_restart": "never"}


def engine(model, **relax):
    from taichipile.engine import Engine

    return Engine(model, Relaxation(solver="cg", **relax), capacity=64)


def in_balance(eng, model, tol):
    """Every free grain's net force and torque from the stored springs (numpy), and
    from the engine's own independent read-out, below tol."""
    s = eng.state()
    f, tq = balance(s, model.g, floor_torque=model.floor != "gripping")
    free = ~s.fixed
    w = s.mass * model.g
    fe, te = eng.forces()
    return (
        np.all(np.linalg.norm(f[free], axis=1) / w[free] < 1.0001 * tol)
        and np.all(np.abs(tq[free]) / (w[free] * s.radius[free]) < 1.0001 * tol)
        and np.all(np.linalg.norm(fe[free], axis=1) / w[free] < 1.0001 * tol)
        and np.all(np.abs(te[free]) / (w[free] * s.radius[free]) < 1.0001 * tol)
    )


@pytest.mark.parametrize("mu", [0.1, 1.0])
def test_kept_commits_leave_the_forces_the_springs_give(ti_backend, mu):
    # a kept commit writes the trial's springs and corrects the slipped contacts' forces
    # without evaluating them again: if either were wrong, the solver would stop on
    # forces the stored springs do not give, and the recomputed balance would fail
    m = GrainModel(mu=mu)
    eng = engine(m, **NEW)
    reps = grow(eng, m, 24, seed=5)
    assert all(r.converged for r in reps)
    assert sum(r.cg.kept_commits for r in reps) > 0
    assert sum(r.slips for r in reps) > 0  # slips committed from kept springs too
    assert in_balance(eng, m, 1e-4)
    s = eng.state()
    c = s.contacts
    nrm = (s.x[c.j] - s.x[c.i]) / np.linalg.norm(s.x[c.j] - s.x[c.i], axis=1)[:, None]
    fn = -(c.force * nrm).sum(axis=1)
    ft = c.force[:, 1] * nrm[:, 0] - c.force[:, 0] * nrm[:, 1]
    assert np.all(np.abs(ft) <= mu * fn + 1e-9 * m.g)


def test_counters_add_up_to_the_force_evaluations(ti_backend):
    m = GrainModel(mu=1.0)
    for settings in (LEGACY, {}, NEW):  # {}: today's defaults
        reps = grow(engine(m, **settings), m, 16, seed=2)
        for r in reps:
            c = r.cg
            assert c.evals == r.iterations == c.line_search_evals + c.commit_evals
            # one commit per iteration, plus the first point, minus those committed from
            # a kept trial with no evaluation of their own
            assert c.commit_evals == c.iterations + 1 - c.kept_commits
            # each direction along the plain force is one iteration and starts a run;
            # each restart gives one (the first direction is one too, a slip at the last
            # iteration none)
            restarts = c.restarts_slip + c.restarts_period + c.restarts_descent
            assert restarts <= c.steepest == c.runs <= c.iterations
        kept = sum(r.cg.kept_commits for r in reps)
        assert kept == 0 if settings is LEGACY else kept > 0


def test_a_slip_restarts_legacy_cg_and_not_cg_continued(ti_backend):
    m = GrainModel(mu=0.1)
    old = [r.cg for r in grow(engine(m, **LEGACY), m, 16, seed=3)]
    new = [r.cg for r in grow(engine(m, **NEW), m, 16, seed=3)]
    assert sum(c.restarts_slip for c in old) > 0
    assert sum(c.restarts_slip for c in new) == 0


def test_fire_reports_no_cg_counters(ti_backend):
    from taichipile.engine import Engine

    m = GrainModel()
    eng = Engine(m, Relaxation(), capacity=8)
    eng.add_grain(0.0, 1.0, 1.0, 1.0)
    assert eng.relax().cg is None


def test_a_cg_recording_from_before_reads_as_the_legacy_cg_and_keeps_its_name():
    """A recording names no cg_line_search / cg_slip_restart when it predates them: a CG
    one was grown by the legacy CG (it must read so, and keep its campaign name), a FIRE
    one does not depend on them (it reads with today's defaults, so it resumes)."""
    import hashlib
    import json

    from taichipile.ensemble.campaign import point_name
    from taichipile.params import LEGACY, Params

    fresh = Params.from_kwargs(solver="cg", seed=0)
    assert (fresh.relax.cg_line_search, fresh.relax.cg_slip_restart) == ("wolfe", "always")
    for solver in ("cg", "fire"):
        data = Params.from_kwargs(solver=solver, seed=0).to_dict()
        for name in ("cg_line_search", "cg_slip_restart", "seat_iter"):
            del data["relax"][name]  # as written before the parameters existed
        old = Params.from_json(json.dumps(data))
        digest = hashlib.sha1(json.dumps(data, sort_keys=True).encode())
        assert point_name(old).endswith(digest.hexdigest()[:8])
        if solver == "cg":
            assert old.relax.cg_line_search == LEGACY["relax"]["cg_line_search"] == "regula"
            assert old.relax.cg_slip_restart == "always"
            assert old != fresh  # resuming it with today's CG is refused
            assert not point_name(fresh).endswith(digest.hexdigest()[:8])
        else:
            assert old == Params.from_kwargs(solver="fire", seed=0)
