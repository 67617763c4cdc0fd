"""Streaming vibration estimators and the regime label of the seed's Fig. 10 (normal, stick-slip, bouncing, both).

Every update costs O(1) and the memory is O(n_blocks) per scenario, so the same code runs in the 1-kHz live node
(through :class:`VibrationMonitor`) and inside the numba batch kernel (``vib_init`` / ``vib_update`` /
``vib_metrics`` on slices of preallocated arrays, one row per scenario).

Sliding window by blocks: the window of ``window_s`` is cut into ``n_blocks`` blocks of ``block_s = window_s /
n_blocks``. Each sample updates the statistics of the current block only. When a sample falls past the current
block's end, the oldest block is cleared and becomes the current block. The window is therefore the current
(partial) block plus the ``n_blocks - 1`` full blocks before it: its length lies in ``[window_s - block_s,
window_s]``, and an event is forgotten between ``window_s - block_s`` and ``window_s`` after it happened. Min, max,
sums and counts are exact over that span. A sample stands for the interval ``(t_s - dt_s, t_s]`` and belongs to the
block that contains ``t_s``.

Conventions: SI units; hole frame with x lateral and y toward the high side (low side is y < 0); rotation positive
in the drilling direction. Thresholds and their sources: :class:`VibrationParams` and docs/MODEL.md section 5.
"""
from __future__ import annotations

import logging
import math

import numpy as np

from ._jit import kernel
from .errors import ParameterError
from .vibration_params import (  # noqa: F401 (re-exported: the settings and the packed vector's indices)
    N_PARAMS, P_BLOCK_S, P_BOUNCE_FRAC, P_IMPACT_MIN_SEP, P_IMPACT_RATE_THR, P_MAX_SWING, P_MIN_SURFACE, P_MIN_TURNING,
    P_N_BLOCKS, P_SEVERITY_CAP, P_SEVERITY_THR, P_STALL_FRAC, P_STICK_SPEED, P_STUCK_FRAC_THR, P_WHIRL_BAND, P_WHIRL_BAND_FRAC,
    P_WHIRL_MIN_R, P_WINDOW_S, VibrationParams, pack_vibration)

log = logging.getLogger(__name__)

REGIMES = ("normal", "stick_slip", "bouncing", "stick_slip_bouncing", "not_evaluated",
           "torsional_oscillation")  # index = regime code
REGIME_NOT_EVALUATED = 4  # no torsional evidence in the window (MODEL.md 5.2): never "normal"
REGIME_OSCILLATION = 5  # the bit speed swings more than max_swing_fraction x the rotary speed, no sticking
REGIME_UNKNOWN = -1  # OUT_PREV_REGIME when no earlier full window is held
WHIRL_LABELS = {-1: "backward", 0: "none", 1: "forward"}  # whirl direction code -> label

# Scalar state, shape (N_STATE,).
S_STARTED, S_T_ORIGIN, S_LAST_T, S_BLOCK_K, S_BLOCK_END, S_CUR, S_PREV_CONTACT, S_RELEASE_T = range(8)
S_PREV_REGIME = 8  # regime of the full window that ended one window_s before the current block's end, or -1
S_CHANGE_T = 9  # time [s] of the last setpoint change or start (vib_mark_change, the first sample); -inf: none
S_TAGGED = 10  # 1.0 once the bit has been on bottom (WOB > 0) since the rig last meant it off bottom (axial string)
S_SCRATCH = 11  # N_OUT entries of scratch for a block's closing summary (the kernel allocates nothing, _jit.kernel)

# Per-block statistics, shape (n_blocks, N_BLOCK_FIELDS). Sums are time integrals (value * dt_s).
B_DUR, B_EVAL, B_MIN, B_MAX, B_SUM, B_STUCK, B_LOW, B_HIGH = range(8)   # s, s, rad/s, rad/s, rad, s, count, count
B_CONTACT, B_ANGMOM, B_R2, B_SPIN, B_SURF = range(8, 13)               # s, m^2, m^2 s, rad, rad
B_TURN, B_END_REGIME = range(13, 15)  # s turning; regime code of the full window ending at this block's end or -1
# the axial string's bit: s with a measured WOB, s drilling (meant on bottom, tagged, turning), s of it off bottom
# (WOB 0), and the WOB's time integrals over the drilling time [N s], [N^2 s]
B_AXIAL, B_DRILL, B_OFFB, B_WOB, B_WOB2 = range(15, 20)
N_BLOCK_FIELDS = 20

# Metrics written by vib_metrics, shape (N_OUT,).
OUT_SEVERITY, OUT_STUCK_FRACTION, OUT_BIT_MIN, OUT_BIT_MAX, OUT_BIT_MEAN = range(5)
OUT_WHIRL_RATE, OUT_WHIRL_DIR, OUT_LOW_PER_MIN, OUT_HIGH_PER_MIN, OUT_REGIME = range(5, 10)
OUT_IMPACTS_PER_MIN, OUT_BHA_SPEED_MEAN, OUT_CONTACT_FRACTION, OUT_COVERED_S, OUT_EVALUATED_S = range(10, 15)
OUT_TURNING_S, OUT_SURFACE_MEAN, OUT_PREV_REGIME, OUT_SETTLED = range(15, 19)
OUT_SINCE_CHANGE_S, OUT_SETTLING = range(19, 21)  # s since the last change or start (NaN: no sample); 1.0 / 0.0
# the axial string's bit over the drilling time: the share off bottom, the mean WOB [N] and its fluctuation
# std/mean; the drilling time and the time with a measured WOB [s] (0: the WOB is imposed, no bit evidence)
OUT_OFF_BOTTOM_FRACTION, OUT_WOB_MEAN, OUT_WOB_FLUCT, OUT_DRILLING_S, OUT_AXIAL_S = range(21, 26)
N_OUT = 26
N_STATE = S_SCRATCH + N_OUT

# Return codes of vib_init / vib_update.
STATUS_OK = 0          # sample accumulated in the current block
STATUS_NEW_BLOCK = 1   # sample accumulated, and the window slid (a block was dropped) first
STATUS_BAD_INPUT = -1  # a non-finite input or dt_s < 0: sample ignored, state unchanged
STATUS_TIME_BACKWARDS = -2  # t_s below the previous sample's time: sample ignored
STATUS_BAD_SHAPE = -3  # vib_init: array shapes do not match the parameter vector

_BOUNDARY_TOL = 1e-9  # relative to block_s: a sample this close to a block end still belongs to that block


def new_vibration_state(params: VibrationParams, n_scenarios: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Allocate and initialise estimator arrays.

    Returns ``(state, blocks)`` of shapes (N_STATE,) and (n_blocks, N_BLOCK_FIELDS), or, with ``n_scenarios``,
    (n_scenarios, N_STATE) and (n_scenarios, n_blocks, N_BLOCK_FIELDS): pass ``state[i], blocks[i]`` to the njit
    functions. Memory per scenario: 8 * (N_STATE + N_BLOCK_FIELDS * n_blocks) bytes (3496 B by default).
    """
    pv = pack_vibration(params)
    lead = () if n_scenarios is None else (int(n_scenarios),)
    state = np.zeros(lead + (N_STATE,))
    blocks = np.zeros(lead + (params.n_blocks, N_BLOCK_FIELDS))
    for i in np.ndindex(*lead):
        vib_init(state[i], blocks[i], pv)
    return state, blocks


@kernel
def _clear_block(b):
    for j in range(N_BLOCK_FIELDS):
        b[j] = 0.0
    b[B_MIN] = np.inf
    b[B_MAX] = -np.inf
    b[B_END_REGIME] = REGIME_UNKNOWN


@kernel
def vib_init(state, blocks, pv):
    """Reset ``state`` (N_STATE,) and ``blocks`` (n_blocks, N_BLOCK_FIELDS) in place. Returns a STATUS_* code."""
    if state.shape[0] != N_STATE or blocks.shape[1] != N_BLOCK_FIELDS or blocks.shape[0] != int(pv[P_N_BLOCKS]):
        return STATUS_BAD_SHAPE
    for i in range(N_STATE):
        state[i] = 0.0
    state[S_PREV_REGIME] = REGIME_UNKNOWN
    state[S_CHANGE_T] = -np.inf
    for k in range(blocks.shape[0]):
        _clear_block(blocks[k])
    return STATUS_OK


@kernel
def _start(state, t_s, dt_s, in_contact, pv):
    """First sample: the window starts at t_s - dt_s. Its contact flag initialises the onset detector uncounted.
    The start is a change (settling, :func:`vib_mark_change`) unless a later change was marked before it."""
    state[S_CHANGE_T] = max(state[S_CHANGE_T], t_s - dt_s)
    state[S_STARTED] = 1.0
    state[S_T_ORIGIN] = t_s - dt_s
    state[S_LAST_T] = t_s
    state[S_BLOCK_K] = 0.0
    state[S_BLOCK_END] = state[S_T_ORIGIN] + pv[P_BLOCK_S]
    state[S_CUR] = 0.0
    state[S_PREV_CONTACT] = 1.0 if in_contact else 0.0
    state[S_RELEASE_T] = -np.inf
    state[S_PREV_REGIME] = REGIME_UNKNOWN


@kernel
def _advance(state, blocks, t_s, pv):
    """Slide the window so that the current block contains t_s, clearing every block it passes (at most all)."""
    block_s = pv[P_BLOCK_S]
    n = blocks.shape[0]
    k_new = math.ceil((t_s - state[S_T_ORIGIN]) / block_s - _BOUNDARY_TOL) - 1.0
    steps = max(1.0, k_new - state[S_BLOCK_K])
    cur = int(state[S_CUR])
    if steps >= n:
        for k in range(n):
            _clear_block(blocks[k])
        cur = (cur + 1) % n
        state[S_PREV_REGIME] = REGIME_UNKNOWN  # a gap of a window or more: no earlier window to compare with
    else:
        for _ in range(int(steps)):
            cur = (cur + 1) % n
            # this slot held the block one window_s earlier: its end closed the window before the current one
            state[S_PREV_REGIME] = blocks[cur][B_END_REGIME]
            _clear_block(blocks[cur])
    state[S_CUR] = cur
    state[S_BLOCK_K] += steps
    state[S_BLOCK_END] = state[S_T_ORIGIN] + (state[S_BLOCK_K] + 1.0) * block_s


@kernel
def vib_update(state, blocks, t_s, dt_s, bit_speed_rad_s, surface_speed_rad_s, x_m, y_m, vx_m_s, vy_m_s,
               bha_speed_rad_s, in_contact, wob_n, drilling, pv):
    """Add one sample covering ``(t_s - dt_s, t_s]``. O(1); returns a STATUS_* code.

    Bit-speed statistics (min, max, mean) use only samples with ``surface_speed_rad_s >=
    min_surface_speed_rad_s``. The stuck test (bit slower than min(stick_speed_rad_s, stall_fraction * surface))
    uses every sample with the top drive turning (surface at or above min_turning_speed_rad_s or the gate). When
    the window slides, the regime of the window that just ended is kept (O(n_blocks) once per block). A contact
    onset (``in_contact`` False -> True) after at least ``impact_min_separation_s`` out of contact counts one
    impact, on the low side if ``y_m < 0``.

    ``wob_n`` [N] is the weight on bit the axial string computes and ``drilling`` > 0 says that the rig means the bit
    to be on bottom (the autodriller's WOB setpoint, or a block not being picked up); NaN for both when the WOB is
    imposed (no axial string: no bit evidence, the seed's wall-impact proxy decides bouncing). While drilling,
    turning, and once the bit has tagged bottom, the time with WOB <= 0 is off-bottom time (bit bouncing).
    """
    # one sum is non-finite iff some input is NaN/inf (or the sum overflows, which no physical input does)
    if not math.isfinite(t_s + dt_s + bit_speed_rad_s + surface_speed_rad_s + x_m + y_m + vx_m_s + vy_m_s
                         + bha_speed_rad_s) or dt_s < 0.0:
        return STATUS_BAD_INPUT
    if state[S_STARTED] == 0.0:
        _start(state, t_s, dt_s, in_contact, pv)
    elif t_s < state[S_LAST_T]:
        return STATUS_TIME_BACKWARDS
    status = STATUS_OK
    if t_s - state[S_BLOCK_END] > _BOUNDARY_TOL * pv[P_BLOCK_S]:
        _close_block(state, blocks, pv)
        _advance(state, blocks, t_s, pv)
        status = STATUS_NEW_BLOCK
    state[S_LAST_T] = t_s
    b = blocks[int(state[S_CUR])]
    b[B_DUR] += dt_s
    gated = surface_speed_rad_s >= pv[P_MIN_SURFACE]
    if gated or surface_speed_rad_s >= pv[P_MIN_TURNING]:
        b[B_TURN] += dt_s
        if bit_speed_rad_s < min(pv[P_STICK_SPEED], pv[P_STALL_FRAC] * surface_speed_rad_s):
            b[B_STUCK] += dt_s
    if gated:
        b[B_EVAL] += dt_s
        b[B_MIN] = min(b[B_MIN], bit_speed_rad_s)
        b[B_MAX] = max(b[B_MAX], bit_speed_rad_s)
        b[B_SUM] += bit_speed_rad_s * dt_s
    if in_contact:
        b[B_CONTACT] += dt_s
        if state[S_PREV_CONTACT] == 0.0 and t_s - state[S_RELEASE_T] >= pv[P_IMPACT_MIN_SEP] * (1.0 - 1e-9):
            if y_m < 0.0:
                b[B_LOW] += 1.0
            else:
                b[B_HIGH] += 1.0
        state[S_PREV_CONTACT] = 1.0
    else:
        if state[S_PREV_CONTACT] != 0.0:
            state[S_RELEASE_T] = t_s
        state[S_PREV_CONTACT] = 0.0
    if math.isfinite(wob_n) and math.isfinite(drilling):  # the axial string's bit
        b[B_AXIAL] += dt_s
        if drilling <= 0.0:
            state[S_TAGGED] = 0.0  # meant off bottom: a lift-off until the next tag is no bounce
        elif wob_n > 0.0:
            state[S_TAGGED] = 1.0
        if drilling > 0.0 and state[S_TAGGED] != 0.0 and (gated or surface_speed_rad_s >= pv[P_MIN_TURNING]):
            b[B_DRILL] += dt_s
            b[B_WOB] += wob_n * dt_s
            b[B_WOB2] += wob_n * wob_n * dt_s
            if wob_n <= 0.0:
                b[B_OFFB] += dt_s
    b[B_ANGMOM] += (x_m * vy_m_s - y_m * vx_m_s) * dt_s
    b[B_R2] += (x_m * x_m + y_m * y_m) * dt_s
    b[B_SPIN] += bha_speed_rad_s * dt_s
    b[B_SURF] += surface_speed_rad_s * dt_s
    return status


@kernel
def _whirl(dur, angmom, r2, spin, surf, pv, out):
    """Whirl rate as the r^2-weighted mean of (x vy - y vx)/r^2, i.e. sum((x vy - y vx) dt) / sum(r^2 dt)."""
    out[OUT_BHA_SPEED_MEAN] = spin / dur if dur > 0.0 else np.nan
    out[OUT_WHIRL_RATE] = np.nan
    out[OUT_WHIRL_DIR] = 0.0
    if dur <= 0.0 or r2 <= 0.0 or r2 < pv[P_WHIRL_MIN_R] ** 2 * dur:
        return
    rate = angmom / r2
    out[OUT_WHIRL_RATE] = rate
    spin_mean = spin / dur
    ref = spin_mean if spin_mean != 0.0 else surf / dur
    band = max(pv[P_WHIRL_BAND], pv[P_WHIRL_BAND_FRAC] * abs(spin_mean))
    if abs(rate) > band:
        out[OUT_WHIRL_DIR] = 1.0 if (rate > 0.0) == (ref >= 0.0) else -1.0


@kernel
def vib_mark_change(state, t_s):
    """A setpoint (or the operating point) changed at time ``t_s`` [s]: the window is settling until it holds
    only later samples (OUT_SETTLING). Kept across the first sample; cleared by vib_init. O(1)."""
    state[S_CHANGE_T] = t_s


@kernel
def _regime(ev, turn, severity, stuck_fraction, impacts_per_min, swing, surface_mean, axial_s, off_bottom, pv):
    """The regime code of MODEL.md 5.2 from the window's evaluated / turning time [s], its metrics, the bit-speed
    swing max - min over the evaluated samples, the mean surface speed [rad/s], the time with a measured WOB [s] and
    the share of the drilling time off bottom. Bouncing: with a measured WOB (the axial string) the bit off bottom
    for at least bounce_fraction of the drilling time; with an imposed WOB the seed's wall-impact rate."""
    if turn <= 0.0:
        return REGIME_NOT_EVALUATED  # the top drive did not turn: no torsional evidence
    stick = stuck_fraction >= pv[P_STUCK_FRAC_THR] or (ev > 0.0 and severity >= pv[P_SEVERITY_THR])
    if not stick and ev <= 0.0:
        return REGIME_NOT_EVALUATED  # turning below the gate, bit not stalled: the severity test was not made
    bounce = off_bottom >= pv[P_BOUNCE_FRAC] if axial_s > 0.0 else impacts_per_min >= pv[P_IMPACT_RATE_THR]
    code = (1 if stick else 0) + (2 if bounce else 0)
    if code == 0 and ev > 0.0 and swing > pv[P_MAX_SWING] * surface_mean:
        return REGIME_OSCILLATION  # a swing larger than the rotary speed is never normal
    return code


@kernel
def _summarise(blocks, out, pv):
    """Fill ``out`` (N_OUT,) from the blocks held, all but OUT_PREV_REGIME / OUT_SETTLED / OUT_SINCE_CHANGE_S /
    OUT_SETTLING; return the regime."""
    dur = ev = turn = acc = stuck = low = high = contact = angmom = r2 = spin = surf = 0.0
    axial = drill = offb = wob = wob2 = 0.0
    lo = np.inf
    hi = -np.inf
    for k in range(blocks.shape[0]):
        b = blocks[k]
        lo = min(lo, b[B_MIN])
        hi = max(hi, b[B_MAX])
        dur += b[B_DUR]
        ev += b[B_EVAL]
        turn += b[B_TURN]
        acc += b[B_SUM]
        stuck += b[B_STUCK]
        low += b[B_LOW]
        high += b[B_HIGH]
        contact += b[B_CONTACT]
        angmom += b[B_ANGMOM]
        r2 += b[B_R2]
        spin += b[B_SPIN]
        surf += b[B_SURF]
        axial += b[B_AXIAL]
        drill += b[B_DRILL]
        offb += b[B_OFFB]
        wob += b[B_WOB]
        wob2 += b[B_WOB2]
    for j in range(N_OUT):
        out[j] = 0.0
    out[OUT_COVERED_S] = dur
    out[OUT_EVALUATED_S] = ev
    out[OUT_TURNING_S] = turn
    out[OUT_STUCK_FRACTION] = stuck / turn if turn > 0.0 else 0.0
    if ev > 0.0:
        mean = acc / ev
        out[OUT_BIT_MIN] = lo
        out[OUT_BIT_MAX] = hi
        out[OUT_BIT_MEAN] = mean
        den = max(mean, pv[P_STICK_SPEED], 1e-6)
        out[OUT_SEVERITY] = min((hi - lo) / (2.0 * den), pv[P_SEVERITY_CAP])
    else:
        out[OUT_BIT_MIN] = np.nan
        out[OUT_BIT_MAX] = np.nan
        out[OUT_BIT_MEAN] = np.nan
    # Rates refer to at least n_blocks - 1 blocks, so that the first seconds cannot read as a high rate.
    per_min = 60.0 / max(dur, (blocks.shape[0] - 1) * pv[P_BLOCK_S])
    out[OUT_LOW_PER_MIN] = low * per_min
    out[OUT_HIGH_PER_MIN] = high * per_min
    out[OUT_IMPACTS_PER_MIN] = (low + high) * per_min
    out[OUT_CONTACT_FRACTION] = contact / dur if dur > 0.0 else 0.0
    out[OUT_SURFACE_MEAN] = surf / dur if dur > 0.0 else np.nan
    _whirl(dur, angmom, r2, spin, surf, pv, out)
    out[OUT_AXIAL_S] = axial
    out[OUT_DRILLING_S] = drill
    if drill > 0.0:
        out[OUT_OFF_BOTTOM_FRACTION] = offb / drill
        mean_wob = wob / drill
        out[OUT_WOB_MEAN] = mean_wob
        out[OUT_WOB_FLUCT] = math.sqrt(max(wob2 / drill - mean_wob * mean_wob, 0.0)) / mean_wob if mean_wob > 0.0 \
            else 0.0
    swing = hi - lo if ev > 0.0 else 0.0
    code = _regime(ev, turn, out[OUT_SEVERITY], out[OUT_STUCK_FRACTION], out[OUT_IMPACTS_PER_MIN], swing,
                   out[OUT_SURFACE_MEAN], axial, out[OUT_OFF_BOTTOM_FRACTION], pv)
    out[OUT_REGIME] = code
    return code


@kernel
def _close_block(state, blocks, pv):
    """The current block is complete: keep, in it, the regime of the window ending at its end (-1 if that window
    holds less than n_blocks - 0.5 blocks of samples, e.g. the first seconds). O(n_blocks), once per block."""
    out = state[S_SCRATCH:S_SCRATCH + N_OUT]
    code = _summarise(blocks, out, pv)
    full = out[OUT_COVERED_S] >= (blocks.shape[0] - 0.5) * pv[P_BLOCK_S]
    blocks[int(state[S_CUR])][B_END_REGIME] = code if full else REGIME_UNKNOWN


@kernel
def vib_metrics(state, blocks, out, pv):
    """Write the window's metrics into ``out`` (N_OUT,) (indices OUT_*); return the regime code (index in REGIMES).

    Units: rad/s for speeds and the whirl rate, 1/min for impact rates, s for OUT_COVERED_S / OUT_EVALUATED_S /
    OUT_TURNING_S. Never NaN: severity, stuck fraction, rates, fractions, codes, OUT_PREV_REGIME (-1 = no earlier
    full window), OUT_SETTLED (1.0 when the previous window's regime equals this one's, else 0.0), OUT_SETTLING
    (1.0 while the window still holds samples from before the last change or start, i.e. less than ``window_s``
    since it, or no sample yet). NaN when nothing was evaluated: bit speed min/max/mean (no sample above the
    surface-speed gate), whirl rate (orbit below ``whirl_min_radius_m``), mean surface speed (empty window),
    OUT_SINCE_CHANGE_S (no sample yet). Cost O(n_blocks).
    """
    code = _summarise(blocks, out, pv)
    prev = state[S_PREV_REGIME]
    out[OUT_PREV_REGIME] = prev
    out[OUT_SETTLED] = 1.0 if prev == code else 0.0
    if state[S_STARTED] == 0.0:
        out[OUT_SINCE_CHANGE_S] = np.nan
        out[OUT_SETTLING] = 1.0
    else:
        since = state[S_LAST_T] - state[S_CHANGE_T]
        out[OUT_SINCE_CHANGE_S] = since
        out[OUT_SETTLING] = 1.0 if since < pv[P_WINDOW_S] * (1.0 - 1e-9) else 0.0
    return code


@kernel
def vib_feed(state, blocks, t_s, dt_s, bit_speed_rad_s, surface_speed_rad_s, x_m, y_m, vx_m_s, vy_m_s,
             bha_speed_rad_s, in_contact, wob_n, drilling, pv):
    """Feed whole time series (1-D arrays of equal length; ``dt_s`` an array too) through vib_update (``wob_n``,
    ``drilling``: NaN arrays for an imposed WOB).

    For recorded data and tests. Returns the number of samples ignored (negative status).
    """
    ignored = 0
    for i in range(t_s.shape[0]):
        if vib_update(state, blocks, t_s[i], dt_s[i], bit_speed_rad_s[i], surface_speed_rad_s[i], x_m[i], y_m[i],
                      vx_m_s[i], vy_m_s[i], bha_speed_rad_s[i], in_contact[i], wob_n[i], drilling[i], pv) < 0:
            ignored += 1
    return ignored


def metrics_to_dict(out: np.ndarray) -> dict:
    """Metrics array (N_OUT,) -> dict with SI-named keys and the ``regime`` / ``whirl`` labels."""
    regime = int(out[OUT_REGIME])
    whirl = int(out[OUT_WHIRL_DIR])
    prev = int(out[OUT_PREV_REGIME])
    return {
        "regime": REGIMES[regime], "regime_code": regime, "settled": bool(out[OUT_SETTLED]),
        "previous_regime": REGIMES[prev] if prev >= 0 else "n/a",
        # not evaluated is not zero: NaN here, 'n/a' on the topic and in the summaries
        "severity": float(out[OUT_SEVERITY]) if out[OUT_EVALUATED_S] > 0.0 else math.nan,
        "stuck_fraction": float(out[OUT_STUCK_FRACTION]) if out[OUT_TURNING_S] > 0.0 else math.nan,
        "bit_speed_min_rad_s": float(out[OUT_BIT_MIN]), "bit_speed_max_rad_s": float(out[OUT_BIT_MAX]),
        "bit_speed_mean_rad_s": float(out[OUT_BIT_MEAN]),
        "whirl": WHIRL_LABELS[whirl], "whirl_code": whirl, "whirl_rate_rad_s": float(out[OUT_WHIRL_RATE]),
        "bha_speed_mean_rad_s": float(out[OUT_BHA_SPEED_MEAN]),
        "low_impacts_per_min": float(out[OUT_LOW_PER_MIN]), "high_impacts_per_min": float(out[OUT_HIGH_PER_MIN]),
        "impacts_per_min": float(out[OUT_IMPACTS_PER_MIN]), "contact_fraction": float(out[OUT_CONTACT_FRACTION]),
        "window_covered_s": float(out[OUT_COVERED_S]), "evaluated_s": float(out[OUT_EVALUATED_S]),
        "turning_s": float(out[OUT_TURNING_S]), "surface_speed_mean_rad_s": float(out[OUT_SURFACE_MEAN]),
        "settling": bool(out[OUT_SETTLING]), "since_change_s": float(out[OUT_SINCE_CHANGE_S]),
        # the bit's axial evidence (the axial string); NaN where the WOB is imposed
        "bouncing_evidence": "bit_off_bottom" if out[OUT_AXIAL_S] > 0.0 else "wall_impacts",
        "off_bottom_fraction": float(out[OUT_OFF_BOTTOM_FRACTION]) if out[OUT_DRILLING_S] > 0.0 else math.nan,
        "wob_mean_n": float(out[OUT_WOB_MEAN]) if out[OUT_DRILLING_S] > 0.0 else math.nan,
        "wob_fluctuation": float(out[OUT_WOB_FLUCT]) if out[OUT_DRILLING_S] > 0.0 else math.nan,
        "drilling_s": float(out[OUT_DRILLING_S]),
    }


class VibrationMonitor:
    """Single-scenario wrapper around vib_update / vib_metrics, for the simulator and the live node.

    Args:
        params: thresholds and window (validated here).
        dt_s: default sample interval, s; at most ``params.block_s`` so that every block holds a sample.
    """

    def __init__(self, params: VibrationParams | None = None, dt_s: float = 1e-3) -> None:
        self.params = params if params is not None else VibrationParams()
        self._pv = pack_vibration(self.params)
        dt = float(dt_s)
        if not (math.isfinite(dt) and 0.0 < dt <= self.params.block_s):
            raise ParameterError("dt_s", dt_s, f"a finite value in (0, {self.params.block_s:g}] s "
                                 "(window_s / n_blocks)")
        self.dt_s = dt
        self._state = np.zeros(N_STATE)
        self._blocks = np.zeros((self.params.n_blocks, N_BLOCK_FIELDS))
        self._out = np.zeros(N_OUT)
        self._warned = False
        self.reset()

    def reset(self) -> None:
        """Forget every sample."""
        vib_init(self._state, self._blocks, self._pv)

    def mark_change(self, t_s: float) -> None:
        """A setpoint changed at time ``t_s`` [s]: ``settling`` until a whole window has passed since."""
        vib_mark_change(self._state, float(t_s))

    def reconfigure(self, params: VibrationParams) -> None:
        """Apply new settings (validated first). Thresholds apply at once, keeping the window's samples; a new
        ``window_s`` or ``n_blocks`` (the non-live settings) needs a new monitor."""
        pv = pack_vibration(params)
        if params.window_s != self.params.window_s or params.n_blocks != self.params.n_blocks:
            raise ParameterError("window_s/n_blocks", (params.window_s, params.n_blocks),
                                 f"unchanged {(self.params.window_s, self.params.n_blocks)} on a running monitor")
        self.params, self._pv = params, pv

    def update(self, t_s: float, bit_speed_rad_s: float, surface_speed_rad_s: float, x_m: float, y_m: float,
               vx_m_s: float, vy_m_s: float, bha_speed_rad_s: float, in_contact: bool,
               dt_s: float | None = None, wob_n: float = math.nan, drilling: float = math.nan) -> int:
        """Add the sample at time ``t_s`` (s) covering ``dt_s`` (default: the constructor's). Returns a STATUS_*.
        ``wob_n``, ``drilling``: the axial string's bit (vib_update); NaN (default) where the WOB is imposed.

        Raises :class:`ParameterError` if ``t_s`` is earlier than the previous sample. A non-finite value is
        ignored (STATUS_BAD_INPUT, logged once): the integrator reports numerical faults itself.
        """
        status = vib_update(self._state, self._blocks, float(t_s), self.dt_s if dt_s is None else float(dt_s),
                            float(bit_speed_rad_s), float(surface_speed_rad_s), float(x_m), float(y_m),
                            float(vx_m_s), float(vy_m_s), float(bha_speed_rad_s), bool(in_contact), float(wob_n),
                            float(drilling), self._pv)
        if status == STATUS_TIME_BACKWARDS:
            raise ParameterError("t_s", t_s, f"at least the previous sample time {self._state[S_LAST_T]!r} s")
        if status == STATUS_BAD_INPUT and not self._warned:
            self._warned = True
            log.warning("vibration monitor ignored a non-finite sample at t_s=%r (further ones silently)", t_s)
        return status

    @property
    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(state, blocks, pv)``: the live arrays, for an njit kernel that calls vib_update on them itself."""
        return self._state, self._blocks, self._pv

    def metrics_array(self) -> np.ndarray:
        """A copy of the metrics vector, shape (N_OUT,), indices OUT_*."""
        vib_metrics(self._state, self._blocks, self._out, self._pv)
        return self._out.copy()

    def metrics(self) -> dict:
        """The window's metrics as a dict (see :func:`metrics_to_dict`)."""
        vib_metrics(self._state, self._blocks, self._out, self._pv)
        return metrics_to_dict(self._out)

    @property
    def regime(self) -> str:
        """Current regime label, one of REGIMES."""
        return REGIMES[vib_metrics(self._state, self._blocks, self._out, self._pv)]

