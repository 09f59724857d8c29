"""Taichi kernels of the engine: the relaxation loop, rebuilds, read-out.

All storage is packed ``ti.ndarray`` arguments (layout in :mod:`.laws`), so
capacities grow by reallocation without recompiling, and a launch passes few
arrays. Importing this module imports Taichi but does not start it.

Determinism: every kernel that sums floats runs inside one serialized loop
(Taichi runs loops nested in a serialized loop serially), so forces are summed in
the canonical pair order whatever the thread count. One launch of
:func:`fire_run` runs up to ``steps`` iterations, rebuilding the neighbour list
in-kernel when a grain has moved more than skin/2; it returns when the relaxation
stops, when a capacity must grow (Python reallocates and calls again), or when
the batch is done.
"""

import taichi as ti

from .laws import (
    C_DTH,
    C_DX,
    C_DY,
    C_FX,
    C_FY,
    C_II,
    C_IM,
    C_MASS,
    C_OM,
    C_RAD,
    C_RX,
    C_RY,
    C_TF,
    C_TH,
    C_TQ,
    C_VX,
    C_VY,
    C_X,
    C_Y,
    I_BROKEN,
    I_BUF,
    I_DTMIN,
    I_FIXED_NEW,
    I_ITER,
    I_MADE,
    I_NBUILT,
    I_NEED,
    I_NEG,
    I_NPAIR,
    I_PENDING,
    I_POS,
    I_REBUILDS,
    I_SLIPS,
    J_FIXED,
    J_TFT,
    N_IST,
    P_ALPHA0,
    P_CELL,
    P_DMAX,
    P_DT0,
    P_DTMAX,
    P_DTMIN,
    P_FALPHA,
    P_FDEC,
    P_FINC,
    P_FIXFLOOR,
    P_G,
    P_KN,
    P_KNF,
    P_KT,
    P_KTF,
    P_MAXIT,
    P_NDELAY,
    P_NNEG,
    P_ROLL,
    P_SKIN,
    P_TOL,
    S_ALPHA,
    S_DT,
    S_ENERGY,
    S_FMAX,
    S_P,
    S_TMAX,
    ST_CONVERGED,
    ST_DTMIN,
    ST_MAXIT,
    ST_NAN,
    ST_RUNNING,
    ST_STALLED,
    energy,
    floor_pass,
    pair_pass,
    rebuild,
)

F1 = ti.types.ndarray(dtype=ti.f64, ndim=1)
F2 = ti.types.ndarray(dtype=ti.f64, ndim=2)
I1 = ti.types.ndarray(dtype=ti.i64, ndim=1)
I2 = ti.types.ndarray(dtype=ti.i32, ndim=2)
I3 = ti.types.ndarray(dtype=ti.i32, ndim=3)
OUT = ti.types.vector(12, ti.f64)


@ti.kernel
def set_grain(G: F2, GI: I2, ctl: F1, i: ti.i32, px: ti.f64, py: ti.f64, r: ti.f64, m: ti.f64):
    for c in range(G.shape[1]):
        G[i, c] = 0.0
    for c in range(GI.shape[1]):
        GI[i, c] = 0
    G[i, C_X] = px
    G[i, C_Y] = py
    G[i, C_RAD] = r
    G[i, C_MASS] = m
    G[i, C_IM] = 1.0 / m
    G[i, C_II] = 1.0 / (0.5 * m * r * r)
    ctl[P_CELL] = ti.max(ctl[P_CELL], 2.0 * r + ctl[P_SKIN])


@ti.kernel
def fire_run(
    G: F2,
    GI: I2,
    PI: I3,
    PT: F2,
    PS: I2,
    CL: I2,
    ctl: F1,
    ist: I1,
    n: ti.i32,
    steps: ti.i32,
    fresh: ti.i32,
) -> OUT:
    """FIRE 2.0 with rotations; up to ``steps`` iterations of this relaxation.

    ``fresh = 1`` starts a relaxation: velocities, pending increments and the FIRE
    state are reset and the neighbour list is rebuilt, so the outcome depends only
    on the state at the start. One iteration: evaluate forces at the current
    positions (consuming dx, dth into the springs), test convergence, FIRE
    bookkeeping (P = F.v + tau omega over free grains; velocity mixing with the
    generalised norms |v|^2 = v^2 + (omega r)^2, |F|^2 = F^2 + (tau/r)^2),
    semi-implicit Euler move with a per-iteration cap ``dmax`` on |dx| and r|dtheta|.

    Returns (status, iterations, max_force, max_torque, slips, made, broken,
    energy, rebuilds, need, newly_fixed, dt).
    """
    status = ST_RUNNING
    g = ctl[P_G]
    tol2 = ctl[P_TOL] * ctl[P_TOL]
    dtmax = ctl[P_DTMAX]
    dtmin = ctl[P_DTMIN]
    finc = ctl[P_FINC]
    fdec = ctl[P_FDEC]
    alpha0 = ctl[P_ALPHA0]
    falpha = ctl[P_FALPHA]
    dmax = ctl[P_DMAX]
    ndelay = ti.cast(ctl[P_NDELAY], ti.i64)
    nnegmax = ti.cast(ctl[P_NNEG], ti.i64)
    maxit = ti.cast(ctl[P_MAXIT], ti.i64)
    hs2 = 0.25 * ctl[P_SKIN] * ctl[P_SKIN]
    ti.loop_config(serialize=True)
    for step in range(steps):
        if step == 0 and fresh == 1:
            for i in range(n):
                G[i, C_VX] = 0.0
                G[i, C_VY] = 0.0
                G[i, C_OM] = 0.0
                G[i, C_DX] = 0.0
                G[i, C_DY] = 0.0
                G[i, C_DTH] = 0.0
            ctl[S_DT] = ctl[P_DT0]
            ctl[S_ALPHA] = alpha0
            ctl[S_FMAX] = 0.0
            ctl[S_TMAX] = 0.0
            ctl[S_P] = 0.0
            for k in range(N_IST):
                if k != I_BUF and k != I_NPAIR and k != I_NBUILT:  # these persist
                    ist[k] = 0
            ist[I_PENDING] = 1
        if ist[I_PENDING] == 1:
            status = rebuild(G, GI, PI, PT, PS, CL, ctl, ist, n)
            if status != ST_RUNNING:
                break
        floor_pass(G, GI, ctl, ist, n)
        pair_pass(G, PI, PT, ctl, ist)
        fmax2 = 0.0
        tmax2 = 0.0
        power = 0.0
        vv = 0.0
        ff = 0.0
        for i in range(n):
            if GI[i, J_FIXED] == 0:
                imass = G[i, C_IM]
                ir = 1.0 / G[i, C_RAD]
                fx = G[i, C_FX]
                fy = G[i, C_FY]
                tq = G[i, C_TQ]
                f2 = fx * fx + fy * fy
                t2 = tq * tq * ir * ir
                fmax2 = ti.max(fmax2, f2 * imass * imass)
                tmax2 = ti.max(tmax2, t2 * imass * imass)
                om = G[i, C_OM]
                power += fx * G[i, C_VX] + fy * G[i, C_VY] + tq * om
                vv += G[i, C_VX] ** 2 + G[i, C_VY] ** 2 + (om * G[i, C_RAD]) ** 2
                ff += f2 + t2
        ig = 1.0 / g
        ctl[S_FMAX] = ti.sqrt(fmax2) * ig
        ctl[S_TMAX] = ti.sqrt(tmax2) * ig
        ctl[S_P] = power
        it = ist[I_ITER]
        if not (ff < 1e300 and power == power):
            status = ST_NAN
            break
        gg = g * g
        if fmax2 < tol2 * gg and tmax2 < tol2 * gg:
            status = ST_CONVERGED
            break
        if it >= maxit:
            status = ST_MAXIT
            break
        dt = ctl[S_DT]
        alpha = ctl[S_ALPHA]
        back = 0
        if power > 0.0:
            ist[I_POS] += 1
            ist[I_NEG] = 0
            if ist[I_POS] > ndelay:
                dt = ti.min(dt * finc, dtmax)
                alpha *= falpha
        else:
            ist[I_POS] = 0
            ist[I_NEG] += 1
            if ist[I_NEG] > nnegmax:
                status = ST_STALLED
                break
            if it >= ndelay:
                if dt * fdec >= dtmin:
                    dt *= fdec
                else:
                    ist[I_DTMIN] += 1
                    if ist[I_DTMIN] > nnegmax:
                        status = ST_DTMIN
                        break
                alpha = alpha0
            back = 1
        ctl[S_DT] = dt
        ctl[S_ALPHA] = alpha
        c1 = 1.0
        c2 = 0.0
        if back == 0 and ff > 0.0:
            c1 = 1.0 - alpha
            c2 = alpha * ti.sqrt(vv / ff)
        need = 0
        for i in range(n):
            if GI[i, J_FIXED] == 0:
                r = G[i, C_RAD]
                vx = G[i, C_VX]
                vy = G[i, C_VY]
                om = G[i, C_OM]
                bx = 0.0
                by = 0.0
                bt = 0.0
                if back == 1:
                    bx = -0.5 * dt * vx
                    by = -0.5 * dt * vy
                    bt = -0.5 * dt * om
                    vx = 0.0
                    vy = 0.0
                    om = 0.0
                fx = G[i, C_FX]
                fy = G[i, C_FY]
                tq = G[i, C_TQ]
                vx = c1 * (vx + dt * fx * G[i, C_IM]) + c2 * fx
                vy = c1 * (vy + dt * fy * G[i, C_IM]) + c2 * fy
                om = c1 * (om + dt * tq * G[i, C_II]) + c2 * tq / (r * r)
                s2 = (vx * vx + vy * vy) * dt * dt
                if s2 > dmax * dmax:
                    sc = dmax / ti.sqrt(s2)
                    vx *= sc
                    vy *= sc
                s = dt * ti.abs(om) * r
                if s > dmax:
                    om *= dmax / s
                ddx = bx + dt * vx
                ddy = by + dt * vy
                ddt = bt + dt * om
                x = G[i, C_X] + ddx
                y = G[i, C_Y] + ddy
                G[i, C_X] = x
                G[i, C_Y] = y
                G[i, C_TH] += ddt
                G[i, C_DX] = ddx
                G[i, C_DY] = ddy
                G[i, C_DTH] = ddt
                G[i, C_VX] = vx
                G[i, C_VY] = vy
                G[i, C_OM] = om
                ex = x - G[i, C_RX]
                ey = y - G[i, C_RY]
                if ex * ex + ey * ey > hs2:
                    need = 1
        ist[I_ITER] = it + 1
        if need == 1:
            ist[I_PENDING] = 1
    if status != ST_RUNNING and status <= ST_DTMIN:
        ctl[S_ENERGY] = energy(G, GI, PI, PT, ctl, ist, n)
        if status == ST_CONVERGED and ctl[P_FIXFLOOR] > 0.5:
            c = 0
            for i in range(n):
                if GI[i, J_FIXED] == 0 and G[i, C_RAD] - G[i, C_Y] > 0.0:
                    GI[i, J_FIXED] = 1
                    GI[i, J_TFT] = 0
                    G[i, C_TF] = 0.0
                    G[i, C_VX] = 0.0
                    G[i, C_VY] = 0.0
                    G[i, C_OM] = 0.0
                    c += 1
            ist[I_FIXED_NEW] = c
    return OUT(
        status,
        ist[I_ITER],
        ctl[S_FMAX],
        ctl[S_TMAX],
        ist[I_SLIPS],
        ist[I_MADE],
        ist[I_BROKEN],
        ctl[S_ENERGY],
        ist[I_REBUILDS],
        ist[I_NEED],
        ist[I_FIXED_NEW],
        ctl[S_DT],
    )


@ti.kernel
def rebuild_now(
    G: F2, GI: I2, PI: I3, PT: F2, PS: I2, CL: I2, ctl: F1, ist: I1, n: ti.i32
) -> ti.types.vector(2, ti.i64):
    """Rebuild the neighbour list now; returns (status, need)."""
    status = ST_RUNNING
    ti.loop_config(serialize=True)
    for _ in range(1):
        status = rebuild(G, GI, PI, PT, PS, CL, ctl, ist, n)
    return ti.types.vector(2, ti.i64)(status, ist[I_NEED])


@ti.kernel
def displace(G: F2, GI: I2, PI: I3, PT: F2, D: F2, ctl: F1, ist: I1, n: ti.i32):
    """Move grains by D[i] = (dx, dy, dtheta) and evaluate forces once (loads springs)."""
    ti.loop_config(serialize=True)
    for _ in range(1):
        for i in range(n):
            G[i, C_X] += D[i, 0]
            G[i, C_Y] += D[i, 1]
            G[i, C_TH] += D[i, 2]
            G[i, C_DX] = D[i, 0]
            G[i, C_DY] = D[i, 1]
            G[i, C_DTH] = D[i, 2]
        floor_pass(G, GI, ctl, ist, n)
        pair_pass(G, PI, PT, ctl, ist)
        for i in range(n):
            G[i, C_DX] = 0.0
            G[i, C_DY] = 0.0
            G[i, C_DTH] = 0.0


@ti.kernel
def eval_state(
    G: F2, GI: I2, PI: I3, PT: F2, ctl: F1, ist: I1, n: ti.i32, OP: F2, OG: F2
) -> ti.f64:
    """Forces of the current state, no spring touched; returns the energy.

    OP[k] = (fx, fy, overlap): full force on pi[k] from pj[k] (zero unless overlap > 0).
    OG[i] = (floor fx, floor fy, floor overlap, net fx, net fy, net torque); the floor
    force of a fixed grain is left out of OG (the engine reports its reaction).
    """
    kn = ctl[P_KN]
    kt = ctl[P_KT]
    knf = ctl[P_KNF]
    ktf = ctl[P_KTF]
    g = ctl[P_G]
    roll = ctl[P_ROLL]
    b = ti.cast(ist[I_BUF], ti.i32)
    npair = ti.cast(ist[I_NPAIR], ti.i32)
    e = 0.0
    ti.loop_config(serialize=True)
    for _ in range(1):
        for i in range(n):
            r = G[i, C_RAD]
            fo = r - G[i, C_Y]
            OG[i, 0] = 0.0
            OG[i, 1] = 0.0
            OG[i, 2] = fo
            OG[i, 3] = 0.0
            OG[i, 4] = -G[i, C_MASS] * g
            OG[i, 5] = 0.0
            if GI[i, J_FIXED] == 0 and fo > 0.0:
                t = G[i, C_TF] if GI[i, J_TFT] != 0 else 0.0
                OG[i, 0] = -ktf * t
                OG[i, 1] = knf * fo
                OG[i, 3] += OG[i, 0]
                OG[i, 4] += OG[i, 1]
                OG[i, 5] += roll * r * OG[i, 0]
        for k in range(npair):
            i = PI[b, k, 0]
            j = PI[b, k, 1]
            ex = G[j, C_X] - G[i, C_X]
            ey = G[j, C_Y] - G[i, C_Y]
            dist = ti.sqrt(ex * ex + ey * ey)
            ri = G[i, C_RAD]
            rj = G[j, C_RAD]
            delta = ri + rj - dist
            OP[k, 0] = 0.0
            OP[k, 1] = 0.0
            OP[k, 2] = delta
            if delta > 0.0 and dist > 0.0:
                nx = ex / dist
                ny = ey / dist
                t = PT[b, k] if PI[b, k, 2] != 0 else 0.0
                fn = kn * delta
                ft = kt * t
                fx = -fn * nx - ft * ny
                fy = -fn * ny + ft * nx
                OP[k, 0] = fx
                OP[k, 1] = fy
                OG[i, 3] += fx
                OG[i, 4] += fy
                OG[j, 3] -= fx
                OG[j, 4] -= fy
                OG[i, 5] += ri * ft
                OG[j, 5] += rj * ft
        e = energy(G, GI, PI, PT, ctl, ist, n)
    return e
