"""Fixed-step classical RK4 over the string kernel (lumped or distributed, :func:`.distributed.rhs`), deterministic
(same inputs -> bit-identical outputs).

Inputs are held constant over a step (zero-order hold). Before every step the drive's digital control
(:func:`.drive_control.drive_inputs`: the stick-slip controller on the speed setpoint, the PI drive's motor torque)
turns the setpoints ``u`` into the inputs the step holds; its parameters and state are the control array ``c``. A step whose result is not finite is undone and reported by
status, never raised: the caller decides (the simulator reports a numerical fault and can be reset).
"""
from __future__ import annotations

import numpy as np

from . import axial as AX
from ._jit import kernel, njit, prange
from .distributed import (AXIAL_SCRATCH, N_WAVE_HEAD, WS_FR, axial_start, next_wave_phases, rhs, rhs_wave_axial,
                          wave_arrivals_at, wave_axial_scratch, wave_cells_restore, wave_phases, wave_step)
from .drive_control import C_TMEAS, drive_inputs
from .rotor import (MODE_SPEED, N_INPUT, N_OUT, N_STATE, O_TSURF, O_WOB, P_AX, P_DELTA, P_MODE, P_NEL, S_PHI, S_VX, S_VY,
                    S_W, S_WTD, S_X, S_Y, U_BLOCKV, U_SPEED, U_WOB, P_WAVE, finish_outputs)
from .vibration import vib_update

STATUS_OK = 0
STATUS_NONFINITE = 1


@njit(inline="always")
def _stage(tmp, s, k, h, n):
    """tmp = s + h k over the first ``n`` entries (an RK4 stage's state)."""
    for i in range(n):
        tmp[i] = s[i] + h * k[i]


@njit(inline="always")
def _rhs(st, u, p, ds, o, cap, sh):
    """distributed.rhs at the stage state ``st``, except under the characteristics scheme with the axial string
    (``cap`` not empty): the rows its RK4 step takes, with what the step holds read from ``sh``, the state at the
    step's start (distributed.rhs_wave_axial)."""
    if cap.shape[0]:
        rhs_wave_axial(st, u, p, ds, o, sh, cap)
    else:
        rhs(st, u, p, ds, o)


@kernel
def rk4_step(s, u, p, dt, k1, k2, k3, k4, tmp, o, o2, n, cap):
    """Advance the first ``n`` entries of ``s`` in place by one RK4 step of ``dt`` [s] (all of them, except under
    the characteristics scheme, whose nodes (and axial string) are solved by distributed.wave_step and whose held
    entries ``tmp`` already carries (with the axial string the stages read them from ``s``, whose entries from
    ``n`` on the step leaves alone; ``cap`` is then its step scratch, else empty).

    ``o`` receives the outputs at the step's start, ``o2`` is scratch for those of the inner stages.
    """
    if int(p[P_MODE]) == MODE_SPEED:
        s[S_WTD] = u[U_SPEED]  # the kinematic drive turns at the commanded speed
    _rhs(s, u, p, k1, o, cap, s)
    _stage(tmp, s, k1, 0.5 * dt, n)
    _rhs(tmp, u, p, k2, o2, cap, s)
    _stage(tmp, s, k2, 0.5 * dt, n)
    _rhs(tmp, u, p, k3, o2, cap, s)
    _stage(tmp, s, k3, dt, n)
    _rhs(tmp, u, p, k4, o2, cap, s)
    h6 = dt / 6.0
    for i in range(n):
        s[i] += h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(inline="always")
def head_finite(s, n):
    """Whether the first ``n`` entries of ``s`` are all finite: their sum is (a NaN or an infinity makes it NaN
    or infinite), summed in four interleaved partial sums so that the additions do not wait on each other (one
    running sum is a chain of n dependent additions: about 1 us per step at N = 200)."""
    a0 = a1 = a2 = a3 = 0.0
    m = n - n % 4
    for i in range(0, m, 4):
        a0 += s[i]
        a1 += s[i + 1]
        a2 += s[i + 2]
        a3 += s[i + 3]
    for i in range(m, n):
        a0 += s[i]
    return np.isfinite((a0 + a1) + (a2 + a3))


@njit
def outputs_at(s, u, p, c, dt, o):
    """The outputs ``o`` at state ``s`` with the inputs the drive control would hold next (its state unchanged)."""
    ue = np.empty(N_INPUT)
    drive_inputs(s, u, p, c, dt, ue, False)
    if int(p[P_MODE]) == MODE_SPEED:
        s[S_WTD] = ue[U_SPEED]
    rhs(s, ue, p, np.empty(s.shape[0]), o)
    finish_outputs(s, o)


@njit
def advance(s, u, p, c, dt, n_steps, o, step0, vstate, vblocks, pv, monitor):
    """Take ``n_steps`` RK4 steps in place. Returns (status, steps_done).

    ``c`` is the drive-control array (:mod:`.drive_control`), advanced once per step; its measured surface torque
    is the one at the start of the previous step (a one-step measurement delay). ``o`` (shape (13,)) holds the
    outputs evaluated at the final state. With ``monitor`` true, the vibration
    estimators (``vstate``, ``vblocks``, ``pv`` of :mod:`.vibration`) are fed after every step, at time
    (step0 + k + 1) * dt. On a non-finite result the last finite state is kept and STATUS_NONFINITE returned.
    """
    n_state = s.shape[0]
    k1 = np.empty(n_state)
    k2 = np.empty(n_state)
    k3 = np.empty(n_state)
    k4 = np.empty(n_state)
    tmp = np.empty(n_state)
    prev = np.empty(n_state)
    o2 = np.empty(N_OUT)
    ue = np.empty(N_INPUT)
    cprev = np.empty(c.shape[0])
    delta = p[P_DELTA]
    pa = int(p[P_AX])
    n_el = int(p[P_NEL])
    sw = N_STATE + 2 * n_el  # the characteristics scheme's block
    sa = axial_start(p)  # the axial string's block (after the characteristics scheme's, MODEL.md 9.9)
    ss = sa + 2 * n_el + AX.N_AX_SCALAR_STATE
    waves = p[P_WAVE] != 0.0
    n_rk = N_STATE if waves else n_state
    # What a step can change and the finiteness check reads: everything, except under the characteristics scheme,
    # whose step rewrites only the cells it reads (wave_arrivals' ad, au: restored from them on a fault) and whose
    # cells are finite when the node speeds that made them are (MODEL.md 7.7); with the axial string its block too
    n_head = sw + WS_FR + 2 * n_el + 1 if waves else n_state
    # the axial string on the lines: its block, which the wave step integrates (the elements', the BHA's and the
    # block's axial rows, MODEL.md 9.9) and the RK4 stages read held from s; its elements and scalars [ax, ss)
    # saved and checked (the cut surface after them changes in the sweep, after the check)
    ax = sa if waves and pa != 0 else 0
    ad = np.empty(n_el + 1)
    au = np.empty(n_el + 1)
    slot = np.empty(n_el + 1, dtype=np.int64)
    phase = np.empty(n_el + 1, dtype=np.int64)  # the segments' ring positions, kept from step to step
    if waves:
        wave_phases(s, p, phase)
    # the axial string on the lines: the bit's cutting force and contact at the step's start, for the BHA's axial
    # kick after the RK4 step has moved the bit's angle (MODEL.md 9.9; a function of the step's start, so that a run
    # split into several calls is the same run)
    cap = np.empty(AXIAL_SCRATCH if ax else 0)
    autodriller = pa != 0 and int(p[pa + AX.AP_MODE]) == AX.HOIST_AUTODRILLER
    for k in range(n_steps):
        for i in range(n_head):
            prev[i] = s[i]
        if ax:
            prev[ax:ss] = s[ax:ss]
        cprev[:] = c
        drive_inputs(s, u, p, c, dt, ue, True)
        if pa != 0:  # the drawworks' digital control, held over the step like the drive's
            AX.hoist_control(s, u[U_WOB], u[U_BLOCKV], p, sa, pa, n_el, dt)
        if waves:  # the boundary waves held over the step, where the RK4 stages read them (with the axial string
            wave_arrivals_at(s, p, ad, au, slot, phase)  # also the node speeds and frictions of the last wave step)
            if ax:  # (the stages read the held entries from s)
                wave_axial_scratch(s, p, cap)
            else:
                for i in range(sw, sw + N_WAVE_HEAD):
                    tmp[i] = s[i]
        rk4_step(s, ue, p, dt, k1, k2, k3, k4, tmp, o, o2, n_rk, cap)
        if waves:
            wave_step(s, p, dt, ad, au, slot, cap)
            next_wave_phases(p, phase)  # (on a fault the call returns: the next one starts from the state's count)
        c[C_TMEAS] = o[O_TSURF]
        if not (head_finite(s, n_head) and (ax == 0 or head_finite(s[ax:], ss - ax))):
            if waves:
                wave_cells_restore(s, p, ad, au, slot)
            for i in range(n_head):
                s[i] = prev[i]
            if ax:
                s[ax:ss] = prev[ax:ss]
            c[:] = cprev
            outputs_at(s, u, p, c, dt, o)
            return STATUS_NONFINITE, k
        if pa != 0:  # the blades cut the rock where they passed (a finite step's)
            AX.sweep(s, p, sa, ss, pa, n_el, s[S_PHI])
        if monitor:
            x, y = s[S_X], s[S_Y]
            wob, drilling = np.nan, np.nan  # the WOB imposed: no bit evidence
            if pa != 0:  # the axial string's bit force (at the step's start) and whether the rig means it on bottom
                wob = o[O_WOB]
                drilling = u[U_WOB] if autodriller else (
                    1.0 if u[U_BLOCKV] >= 0.0 else 0.0)  # block_velocity: on bottom unless the block is picked up
            vib_update(vstate, vblocks, (step0 + k + 1) * dt, dt, s[S_W], s[S_WTD], x, y, s[S_VX], s[S_VY],
                       s[S_W], x * x + y * y > delta * delta, wob, drilling, pv)
    outputs_at(s, u, p, c, dt, o)
    return STATUS_OK, n_steps


@njit(parallel=True)
def advance_batch(S, U, P, C, dt, n_steps, O, step0, VS, VB, PV, status):
    """Batch form of :func:`advance` with the monitor on: row i of S (N, n_state), U (N, 3), P (N, n_param),
    C (N, drive_control.N_CTL), O (N, 13),
    VS (N, vibration.N_STATE), VB (N, n_blocks, vibration.N_BLOCK_FIELDS) is one scenario; PV is shared."""
    for i in prange(S.shape[0]):
        st, _ = advance(S[i], U[i], P[i], C[i], dt, n_steps, O[i], step0, VS[i], VB[i], PV, True)
        status[i] = st
