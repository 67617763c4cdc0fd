"""The one stepping API shared by the node, the CLI, the sweeps and the tests.

    sim = Simulator(Config())
    sim.set_commands(rotary_speed_rad_s=10.47, wob_n=20e3)
    result = sim.step(10)          # ten RK4 steps of cfg.sim.dt_s
    snap = sim.snapshot()          # state + derived outputs at sim.t_s

Misuse (bad configuration or setpoints) raises :class:`ParameterError`; a numerical failure while stepping is
reported as a status (``result.ok is False``, ``result.message``), the state is not advanced, and ``reset()``
recovers (the scipy.integrate convention).
"""
from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass

import numpy as np

from . import axial as AX
from . import axial_string as AXS
from . import distributed as D
from . import drive_control as DC
from . import rotor as R
from .coupling import lengthened
from .equivalent import Equivalent, critical_wob_n, equivalent
from .errors import ParameterError
from .integrate import STATUS_OK, advance, outputs_at
from .params import Config, DriveParams, PipeParams, SimParams, rpm_to_rad_s
from .settings import replace_dotted, spec_of
from .stability import check_step_stability
from .validation import validate
from .vibration import VibrationMonitor

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class StepResult:
    ok: bool
    steps: int
    message: str = ""


def extended_state(cfg: Config) -> bool:
    """Whether ``cfg``'s kernel state has a block after the 9 + 2N torsional entries (the characteristics scheme's
    waves, the axial string's block), which a live log holds only in its checkpoints (docs/ROS.md)."""
    return cfg.string.model == "distributed" and (cfg.string.scheme == "characteristics" or AXS.axial_on(cfg))


@dataclass(frozen=True)
class Snapshot:
    """State and derived outputs at time ``t_s`` [s] (SI; see rotor.STATE_NAMES / OUTPUT_NAMES).

    ``state`` has 9 + 2N entries: rotor.STATE_NAMES, then the N pipe elements' angles [rad] and speeds [rad/s]
    (distributed string, top first; N = 0 for the lumped model). ``element_friction_n_m`` (N,) is each element's
    friction torque [N m] at this state. ``axial`` is the axial string's block (axial.py: the elements' axial
    displacements [m] and speeds [m/s], then axial.AX_SCALAR_STATE_NAMES, then the cut rock surface, then
    axial.AX_TAIL_NAMES: the pipe added as the string drilled and the block's coordinate shift); empty with
    ``hoist.mode = wob``, as are ``drilling`` (axial_string.DRILLING_NAMES: depths, block, ROP) and
    ``element_tension_n`` (the tension above each element [N]). ``waves`` is the characteristics scheme's block
    (distributed.WS_*: the held waves, the node frictions, the segment torques and the cells; empty with the
    chain).
    """

    t_s: float
    state: np.ndarray  # (9 + 2N,)
    outputs: np.ndarray  # (13,)
    commands: np.ndarray  # (4,) applied speed [rad/s], WOB [N], top-drive torque [N m], block velocity [m/s]
    torque_loss_n_m: float
    fault: str
    targets: np.ndarray | None = None  # (4,) the setpoints; = commands except during the off_bottom start
    element_friction_n_m: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))  # (N,)
    control: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))  # drive_control.STATE_NAMES
    axial: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))  # the axial block (axial.py)
    drilling: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))  # axial_string.DRILLING_NAMES
    element_tension_n: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))  # (N,) axial string
    waves: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))  # the characteristics block (7.7)

    def __post_init__(self) -> None:
        if self.targets is None:
            object.__setattr__(self, "targets", self.commands)

    @property
    def kernel_state(self) -> np.ndarray:
        """The whole kernel state: ``state``, then the characteristics scheme's and the axial string's blocks (what
        Simulator.set_state takes back; the checkpoint of a live log, ROS.md)."""
        return np.concatenate((self.state, self.waves, self.axial))

    @property
    def n_elements(self) -> int:
        return (self.state.shape[0] - R.N_STATE) // 2

    @property
    def element_angles_rad(self) -> np.ndarray:
        return self.state[R.N_STATE:R.N_STATE + self.n_elements]

    @property
    def element_speeds_rad_s(self) -> np.ndarray:
        return self.state[R.N_STATE + self.n_elements:]

    def __getitem__(self, name: str) -> float:
        if name in R.STATE_NAMES:
            return float(self.state[R.STATE_NAMES.index(name)])
        if name in R.OUTPUT_NAMES:
            return float(self.outputs[R.OUTPUT_NAMES.index(name)])
        if name in AXS.DRILLING_NAMES and self.drilling.shape[0]:
            return float(self.drilling[AXS.DRILLING_NAMES.index(name)])
        raise KeyError(name)


def static_lateral_position(eq: Equivalent, wob_n: float, kp: float) -> float:
    """Closed-form rest position y [m] of the BHA under m g sin(alpha) (x = 0, no rotation, T_bit = 0)."""
    kr = eq.kr(wob_n)
    w = eq.weight_lat
    if w <= kr * eq.delta:
        return -w / kr
    return -(w + kp * eq.delta) / (kr + kp)


#: The hole depth is sampled for the rate of penetration at this period of simulated time [s] (MODEL.md 9.6).
ROP_SAMPLE_S = 0.1
#: The off_bottom start updates its setpoints at this period [s] (a rig controller's cycle), between RK4 calls.
PROCEDURE_TICK_S = 0.01


def procedure_end_s(sim: SimParams) -> float:
    """Time [s] at which the off_bottom start hands over to the setpoints (MODEL.md 3.9)."""
    return sim.spinup_s + sim.off_bottom_s + sim.wob_ramp_s


def procedure_tick_steps(sim: SimParams) -> int:
    """Physics steps per tick of the off_bottom start (PROCEDURE_TICK_S at ``sim.dt_s``)."""
    return max(1, int(round(PROCEDURE_TICK_S / sim.dt_s)))


def procedure_inputs(steps: int, speed_rad_s, wob_n, sim: SimParams):
    """Applied (speed, WOB) for the tick that begins at step ``steps``: off_bottom_commands at the tick's end."""
    tick = procedure_tick_steps(sim)
    return off_bottom_commands((steps // tick + 1) * tick * sim.dt_s, speed_rad_s, wob_n, sim)


def off_bottom_commands(t_s, speed_rad_s, wob_n, sim: SimParams):
    """Applied (speed [rad/s], WOB [N]) of the off_bottom start at time ``t_s`` [s] for the setpoints
    (scalars or arrays): the speed ramps from 0 over ``spinup_s`` with WOB 0, turns ``off_bottom_s`` off bottom,
    then the WOB ramps from 0 over ``wob_ramp_s``."""
    t = np.asarray(t_s, dtype=float)
    f_speed = np.clip(t / sim.spinup_s, 0.0, 1.0) if sim.spinup_s > 0.0 else np.ones_like(t)
    t_tag = sim.spinup_s + sim.off_bottom_s
    if sim.wob_ramp_s > 0.0:
        f_wob = np.clip((t - t_tag) / sim.wob_ramp_s, 0.0, 1.0)
    else:
        f_wob = (t >= t_tag).astype(float)
    return speed_rad_s * f_speed, wob_n * f_wob


class Simulator:
    """Single-scenario twin: configuration, state, commands, stepping."""

    def __init__(self, cfg: Config | None = None) -> None:
        self._cfg = validate(cfg or Config())
        self._target = np.array([rpm_to_rad_s(self._cfg.drive.rotary_speed_rpm), self._cfg.bit.wob_n,
                                 self._cfg.drive.torque_n_m, 0.0])
        self._cmd = self._target.copy()
        self._drilled = 0.0  # the pipe added to pipe.length_m as the axial string drills (MODEL.md 9.8)
        self._build(self._cfg)
        self._monitor = VibrationMonitor(self._cfg.vibration, self._cfg.sim.dt_s)
        self.reset()

    # -- configuration -------------------------------------------------------------------------------------------
    @property
    def config(self) -> Config:
        return self._cfg

    @property
    def equivalent(self) -> Equivalent:
        return self._eq

    def _build(self, cfg: Config) -> None:
        """Build the kernel's parameters for ``cfg`` (the user's configuration) at the string's current length."""
        kc = self._kc = lengthened(cfg, self._drilled)  # the string as long as it is now
        self._eq = equivalent(kc)
        self._wob_crit = critical_wob_n(kc)
        self._el = D.string_elements(kc) if kc.string.model == "distributed" else None
        if self._target[R.U_WOB] != self._cmd[R.U_WOB]:  # during the off_bottom start: the target's loads too
            self._checked_loads(kc, float(self._target[R.U_WOB]))
        tz, friction = self._checked_loads(kc, float(self._cmd[R.U_WOB]))
        p = R.pack(self._eq, kc, tz)
        self._p = p if self._el is None else D.pack(p, self._el, friction)
        if self._el is not None and kc.string.scheme == "characteristics":
            self._p = D.pack_waves(self._p, kc)
        self._ax = None
        if AXS.axial_on(kc):
            self._ax = AXS.axial_elements(kc, self._el.depth_m, self._el.length_m, self._drilled)
            self._p = AXS.pack_axial(self._p, kc, self._ax)
        c = DC.pack_control(kc)  # (the controller's gains follow the string's length, as a rig's retuning would)
        old = getattr(self, "_c", None)
        if old is not None and old[DC.C_KIND] == c[DC.C_KIND]:  # same controller: its state runs on
            c[DC.N_CTL_PARAM:] = old[DC.N_CTL_PARAM:]
        elif old is not None:  # a controller switched live: it starts from the current measurements
            c[DC.N_CTL_PARAM:] = old[DC.N_CTL_PARAM:]
            DC.set_active(c, False)
            DC.set_active(c, not self._in_procedure())
        self._c = c

    def _loads(self, cfg: Config, wob_n: float) -> tuple[float, np.ndarray | None]:
        """(T_z [N m], T_i (N,) of the distributed string or None) for this configuration and WOB [N], evaluated
        per 100 N of WOB (coupling caches the results)."""
        from .coupling import element_friction, torque_loss_from_well

        if self._el is not None:
            friction = element_friction(cfg, round(wob_n, -2), self._drilled)
            return float(friction.sum()), friction
        if cfg.pipe.torque_loss_n_m >= 0.0:
            return cfg.pipe.torque_loss_n_m, None
        return torque_loss_from_well(cfg, round(wob_n, -2)), None

    def _checked_loads(self, cfg: Config, wob_n: float) -> tuple[float, np.ndarray | None]:
        """:meth:`_loads`, rejected (ParameterError) when they would make RK4 unstable at this step."""
        tz, friction = self._loads(cfg, wob_n)
        check_step_stability(cfg, tz, self._eq, self._el, friction)
        return tz, friction

    def pipe_loads(self, wob_n: float) -> tuple[float, np.ndarray | None]:
        """(T_z [N m], T_i (N,) or None for the lumped model) of this configuration at WOB ``wob_n`` [N] (the
        string as long as it is now)."""
        return self._loads(self._kc, wob_n)

    def _apply_wob_loads(self, wob_n: float) -> None:
        tz, friction = self._checked_loads(self._kc, wob_n)
        if friction is None:
            self._p[R.P_TZ] = tz
        else:
            D.set_friction(self._p, friction)

    def configure(self, cfg: Config) -> None:
        """Validate and apply a new configuration atomically; the state is kept (``reset()`` to restart) unless
        the string's layout changed (``string.model`` / ``string.elements``), which restarts it."""
        validate(cfg)
        monitor = self._monitor
        if cfg.vibration != self._cfg.vibration or cfg.sim.dt_s != self._cfg.sim.dt_s:
            monitor = VibrationMonitor(cfg.vibration, cfg.sim.dt_s)  # new thresholds or window: start afresh
        backup = self._backup()
        try:
            self._build(cfg)
        except Exception:
            self._restore(backup)
            raise
        old_layout = backup[2].shape
        if monitor is self._monitor and cfg != self._cfg:  # a new operating point: the window settles again
            monitor.mark_change(self.t_s)
            self._marked = self._target.copy()
        self._cfg, self._monitor = cfg, monitor
        if self._p.shape != old_layout or (self._waves and self._s.shape[0] != self._wave_state_end):
            self.reset()  # (the characteristics scheme's cells follow the pipe's length)

    def _backup(self) -> tuple:
        return self._drilled, self._eq, self._p, self._wob_crit, self._el, self._c, self._ax, self._kc

    def _restore(self, backup: tuple) -> None:
        self._drilled, self._eq, self._p, self._wob_crit, self._el, self._c, self._ax, self._kc = backup

    def update(self, **dotted: object) -> None:
        """``sim.update(**{"bit.wob_n": 3e4})``: apply dotted-key changes atomically (validated)."""
        self.configure(replace_dotted(self._cfg, dotted))

    # -- commands ------------------------------------------------------------------------------------------------
    def set_commands(self, rotary_speed_rad_s: float | None = None, wob_n: float | None = None,
                     top_drive_torque_n_m: float | None = None, block_velocity_m_s: float | None = None) -> None:
        """Set the setpoints (SI). Each is range-checked; a rejected one leaves all unchanged. They apply at once,
        or, during the off_bottom start, as its ramps reach them. ``block_velocity_m_s`` (positive = lowering)
        moves the block with ``hoist.mode = block_velocity``."""
        d = self._cfg.drive
        new = self._target.copy()
        if rotary_speed_rad_s is not None:
            vmax = rpm_to_rad_s(d.max_rotary_speed_rpm)
            _check_cmd("rotary_speed_rad_s", rotary_speed_rad_s, 0.0, vmax, "rad/s")
            new[R.U_SPEED] = rotary_speed_rad_s
        if wob_n is not None:
            _check_cmd("wob_n", wob_n, 0.0, self._wob_crit, "N", hi_open=True)
            new[R.U_WOB] = wob_n
        if top_drive_torque_n_m is not None:
            spec = _TORQUE_SPEC  # the range of drive.torque_n_m, the setting's one definition
            _check_cmd("top_drive_torque_n_m", top_drive_torque_n_m, spec.lo, spec.hi, spec.unit)
            new[R.U_TORQUE] = top_drive_torque_n_m
        if block_velocity_m_s is not None:
            vmax = self._cfg.hoist.max_block_speed_m_s
            _check_cmd("block_velocity_m_s", block_velocity_m_s, -vmax, vmax, "m/s")
            if block_velocity_m_s != 0.0 and self._cfg.hoist.mode != "block_velocity":  # accepted but ignored
                raise ParameterError("block_velocity_m_s", block_velocity_m_s,  # would mislead a rig client
                                     f"0 unless hoist.mode = block_velocity (it is {self._cfg.hoist.mode})")
            new[R.U_BLOCKV] = block_velocity_m_s
        if self._in_procedure():  # the start reaches the target later: check its loads now, so step() never raises
            if new[R.U_WOB] != self._target[R.U_WOB]:
                self._checked_loads(self._kc, float(new[R.U_WOB]))
            self._apply(self._procedure_commands(new))
        else:
            self._apply(new)
        if self._moved(new):  # the same setpoint again, or a controller's small modulation, is no change
            self._monitor.mark_change(self.t_s)
            self._marked = new.copy()
        self._target = new

    def _moved(self, new: np.ndarray) -> bool:
        """Whether setpoints ``new`` are a new operating point: a move by more than vibration.change_fraction of
        a setpoint's value at the last marked change (or at the start), or any move from 0."""
        step = np.abs(new - self._marked)
        return bool(np.any(step > self._cfg.vibration.change_fraction * np.abs(self._marked))
                    or np.any((self._marked == 0.0) & (step > 0.0)))

    def _apply(self, applied: np.ndarray) -> None:
        """Make ``applied`` the kernel's inputs, recomputing the pipe loads when the WOB changed."""
        if applied[R.U_WOB] != self._cmd[R.U_WOB]:
            self._apply_wob_loads(float(applied[R.U_WOB]))
        self._cmd = applied.copy()

    def _in_procedure(self) -> bool:
        return self._procedure and self.t_s < procedure_end_s(self._cfg.sim)

    @property
    def starting(self) -> bool:
        """True during the off_bottom start (before drilling: the vibration estimators are not fed)."""
        return self._in_procedure()

    def _procedure_commands(self, target: np.ndarray) -> np.ndarray:
        """The off_bottom start's inputs for the tick that begins now (evaluated at the tick's end)."""
        out = target.copy()
        speed, wob = procedure_inputs(self._steps, target[R.U_SPEED], target[R.U_WOB], self._cfg.sim)
        out[R.U_SPEED], out[R.U_WOB] = float(speed), float(wob)
        return out

    @property
    def commands(self) -> np.ndarray:
        """The inputs the kernel applies now (speed [rad/s], WOB [N], torque [N m])."""
        return self._cmd.copy()

    @property
    def targets(self) -> np.ndarray:
        """The setpoints (speed [rad/s], WOB [N], torque [N m]); the applied ones follow the off_bottom start."""
        return self._target.copy()

    # -- state -----------------------------------------------------------------------------------------------------
    def reset(self, initial: str | None = None) -> None:
        """Restore the initial state (``cfg.sim.initial_state`` unless given); parameters and setpoints are kept.

        ``rest``: at rest under gravity, no twist; ``steady``: steady rotation at the setpoints; ``off_bottom``: at
        rest, then the rig's start (off_bottom_commands) brings the setpoints in (MODEL.md 3.9)."""
        mode = initial or self._cfg.sim.initial_state
        if mode not in ("rest", "steady", "off_bottom"):
            raise ParameterError("sim.initial_state", mode, "'rest', 'steady' or 'off_bottom'")
        self._steps = 0
        if self._drilled != 0.0:  # the string is as configured again
            self._drilled = 0.0
            self._build(self._cfg)
        self._marked = self._target.copy()  # the operating point settling is measured from (set_commands)
        self._procedure = mode == "off_bottom"
        self._apply(self._procedure_commands(self._target) if self._procedure else self._target.copy())
        s = np.zeros(D.state_size(int(self._p[R.P_NEL])))
        s[R.S_Y] = static_lateral_position(self._eq, float(self._cmd[R.U_WOB]), self._cfg.contact.stiffness_n_m)
        if mode == "steady":
            from .steady import steady_state

            s = steady_state(D.chain_params(self._p) if self._waves else self._p, self._cmd, s)
        if self._waves:
            s = np.concatenate((s, D.waves_from_chain(s, self._p)))
        if self._ax is not None:
            s = np.concatenate((s, AXS.static_state(self._cfg, self._ax, float(self._cmd[R.U_WOB]),
                                                    float(s[R.S_PHI]), off_bottom=mode == "off_bottom")))
        self._s = s
        self._o = np.zeros(R.N_OUT)
        self._fault = ""
        self._monitor.reset()
        DC.reset_state(self._c, active=not self._procedure)  # the controller acts from drilling on
        self._refresh_outputs()
        self._c[DC.C_TMEAS] = self._o[R.O_TSURF]  # the controller's first measurement
        self._start_drilling_record()

    def _refresh_outputs(self) -> None:
        outputs_at(self._s, self._cmd, self._p, self._c, self._cfg.sim.dt_s, self._o)

    @property
    def t_s(self) -> float:
        """Simulated time [s], counted as steps x dt (exact and deterministic)."""
        return self._steps * self._cfg.sim.dt_s

    @property
    def fault(self) -> str:
        return self._fault

    def step(self, n: int = 1) -> StepResult:
        """Take ``n`` RK4 steps with the current commands. Never raises on numerical failure."""
        if self._fault:
            return StepResult(False, 0, self._fault)
        n, done = int(n), 0
        while done < n:
            k = n - done
            starting = self._in_procedure()
            if self._ax is not None:  # the hole depth is sampled for the ROP at fixed marks, between kernel calls
                k = min(k, self._rop_every - self._steps % self._rop_every)
            if starting:  # the start's setpoints change at tick boundaries, between kernel calls
                tick = procedure_tick_steps(self._cfg.sim)
                k = min(k, tick - self._steps % tick)
                self._apply(self._procedure_commands(self._target))
            elif self._procedure:  # drilling begins: the vibration verdicts cover drilling only
                self._procedure = False
                self._apply(self._target.copy())
                self._monitor.reset()
                DC.set_active(self._c, True)  # and the stick-slip controller is switched on
            status, k_done = self._advance(k, monitor=not starting)
            done += k_done
            if self._ax is not None and status == STATUS_OK and self._steps % self._rop_every == 0:
                self._note_hole_depth()
                self._lengthen_if_drilled()
            if status != STATUS_OK:
                self._fault = (f"non-finite state at t = {self.t_s:.6f} s; state held at the last finite value, "
                               "call reset()")
                log.error(self._fault)
                return StepResult(False, done, self._fault)
        return StepResult(True, done)

    def _advance(self, k: int, monitor: bool = True) -> tuple[int, int]:
        vstate, vblocks, pv = self._monitor.arrays
        status, done = advance(self._s, self._cmd, self._p, self._c, self._cfg.sim.dt_s, k, self._o, self._steps,
                               vstate, vblocks, pv, monitor)
        self._steps += int(done)
        return status, int(done)

    # -- drilling progress (axial string) --------------------------------------------------------------------------
    def _deep_z(self) -> float:
        """The hole bottom's axial coordinate: the deepest cut, or the bit if it is deeper (axial_string)."""
        return AXS.hole_bottom_z(self._s[self._axial_start:], self._ax.mass_kg.shape[0])

    def _start_drilling_record(self) -> None:
        """At a (re)start: the hole bottom's axial coordinate that is at MD pipe.length_m, and the ROP history."""
        self._bottom0_z = self._deep_z() if self._ax is not None else 0.0
        self._depth_hist = [(self.t_s, self._bottom0_z)]
        self._rop_every = max(1, int(round(ROP_SAMPLE_S / self._cfg.sim.dt_s)))

    def _note_hole_depth(self) -> None:
        """Append (t, hole bottom) at a sampling mark (every ROP_SAMPLE_S of simulated time, whatever the calls to
        step(): the node and simulate see the same samples); keep one sample at or before t - hoist.rop_window_s."""
        hist, t0 = self._depth_hist, self.t_s - self._cfg.hoist.rop_window_s
        hist.append((self.t_s, self._deep_z()))
        while len(hist) > 2 and hist[1][0] <= t0:
            del hist[0]

    def _lengthen_if_drilled(self) -> None:
        """At a sampling mark: once the hole is hoist.lengthen_every_m deeper than the string is long, add the
        pipe drilled at the top (MODEL.md 9.8): the elements, the torque-drag geometry and the axial constants are
        rebuilt for the longer string and the state is carried over (axial_string.lengthened_state)."""
        every = self._cfg.hoist.lengthen_every_m
        d = self._deep_z() - self._bottom0_z
        if every > 0.0 and d >= every:
            self._lengthen(d)

    def _lengthen(self, d: float) -> None:
        """Add ``d`` [m] of pipe at the top of the axial string (the string having moved ``d`` down the hole)."""
        el, ax, backup = self._el, self._ax, self._backup()
        self._drilled += d
        try:
            self._build(self._cfg)
        except ParameterError as exc:  # (the longer string would not be stable at sim.dt_s, say): keep drilling
            self._restore(backup)      # on the string as it is, and say so once
            if not getattr(self, "_lengthen_warned", False):
                log.warning("the string does not lengthen any more as the bit drills: %s", exc)
                self._lengthen_warned = True
            return
        nt, na = D.state_size(el.n), int(D.axial_start(backup[2]))
        s = AXS.lengthened_state(np.concatenate((self._s[:nt], self._s[na:])), el.n, el, self._el, ax, self._ax, d)
        if self._waves:  # the lines' waves carried over onto the longer string's cells (MODEL.md 9.9)
            cell = math.sqrt(self._kc.pipe.shear_modulus_pa / self._kc.pipe.density_kg_m3) * self._kc.sim.dt_s
            blk = D.lengthened_waves(self._s[nt:na], backup[2], self._p, d, cell, float(self._s[R.S_WTD]))
            s = np.concatenate((s[:nt], blk, s[nt:]))
        self._s = s
        self._depth_hist = [(t, z - d) for t, z in self._depth_hist]
        self._refresh_outputs()

    def _rop_m_s(self) -> float:
        """The hole drilled over the last hoist.rop_window_s (linear between the samples around its start) / the
        window; since the start while the window is longer than the run."""
        hist, t = self._depth_hist, self.t_s
        t0 = max(t - self._cfg.hoist.rop_window_s, hist[0][0])
        if t <= t0:
            return 0.0
        (ta, za), (tb, zb) = hist[0], hist[1] if len(hist) > 1 else hist[0]
        z0 = za if tb <= ta else za + (zb - za) * min(max((t0 - ta) / (tb - ta), 0.0), 1.0)
        return (self._deep_z() - z0) / (t - t0)

    def record(self, n_samples: int, every: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Step ``n_samples * every`` times, sampling after every ``every`` steps.

        Returns (t [s] (n,), states (n, 9 + 2N), outputs (n, rotor.N_OUT)); stops early (shorter arrays) on a
        numerical fault. The axial block is not recorded here (Snapshot.axial has it).
        """
        t = np.empty(n_samples)
        nt = self._n_torsional
        states = np.empty((n_samples, nt))
        outs = np.empty((n_samples, R.N_OUT))
        for i in range(n_samples):
            if not self.step(every).ok:
                return t[:i], states[:i], outs[:i]
            t[i] = self.t_s
            states[i] = self._s[:nt]
            outs[i] = self._o
        return t, states, outs

    def kernel_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Copies of (state (9 + 2N [+ the axial block],), commands (rotor.N_INPUT,), packed parameters (distributed.param_size(N),), drive control
        (drive_control.N_CTL,)): one row of the batch engine."""
        return self._s.copy(), self._cmd.copy(), self._p.copy(), self._c.copy()

    def vibration(self) -> dict:
        """The vibration estimators over the sliding window (see :func:`.vibration.metrics_to_dict`)."""
        return self._monitor.metrics()

    def snapshot(self) -> Snapshot:
        friction = np.zeros(int(self._p[R.P_NEL]))
        if friction.shape[0]:
            D.element_friction(self._s, self._p, friction)
        nt, na = self._n_torsional, self._axial_start
        axial, drilling, tension = np.zeros(0), np.zeros(0), np.zeros(0)
        if self._ax is not None:
            axial = self._s[na:].copy()
            drilling = AXS.drilling_values(axial, self._ax.mass_kg.shape[0], self._cfg.pipe.length_m,
                                           self._bottom0_z, self._rop_m_s(), float(self._o[R.O_WOB]))
            tension = AXS.element_tensions_n(axial, self._ax)
        waves = self._s[nt:na].copy() if self._waves else np.zeros(0)
        return Snapshot(self.t_s, self._s[:nt].copy(), self._o.copy(), self._cmd.copy(), float(self._p[R.P_TZ]),
                        self._fault, self._target.copy(), friction, self._c[DC.N_CTL_PARAM:].copy(),
                        axial, drilling, tension, waves)

    @property
    def _waves(self) -> bool:
        """The characteristics scheme (string.scheme): its block follows the 9 + 2N torsional entries."""
        return self._p[R.P_WAVE] != 0.0

    @property
    def _wave_state_end(self) -> int:
        """Length of the kernel state under the characteristics scheme (its cells follow the pipe's length; the
        axial string's block follows them)."""
        n = int(self._p[R.P_NEL])
        end = self._n_torsional + D.wave_state_size(n, int(self._p[int(self._p[R.P_WAVE]) + 1]))
        return end + (AX.state_size(n, self._kc.bit.surface_cells) if self._ax is not None else 0)

    @property
    def _axial_start(self) -> int:
        """Index of the axial string's block in the kernel state (distributed.axial_start)."""
        return int(D.axial_start(self._p))

    @property
    def _n_torsional(self) -> int:
        return D.state_size(int(self._p[R.P_NEL]))

    def set_state(self, state: np.ndarray, t_s: float | None = None, control: np.ndarray | None = None,
                  axial: np.ndarray | None = None) -> None:
        """Replace the state vector (shape (9 + 2N,), or the whole kernel state with the axial block appended) and,
        with ``t_s`` [s], the time since the start (the clock of the off_bottom start; rounded to whole steps),
        with ``control`` the drive control's state (drive_control.STATE_NAMES, as Snapshot.control), with
        ``axial`` the axial block (as Snapshot.axial; kept when not given); for tests and re-simulation."""
        backup = self._backup()
        try:
            state = self._whole_state(np.asarray(state, dtype=float), axial)
        except Exception:
            self._restore(backup)  # (a string length the state asked for is not kept)
            raise
        if control is not None:
            control = np.asarray(control, dtype=float)
            if control.shape != (DC.N_CTL - DC.N_CTL_PARAM,) or not np.isfinite(control).all():
                raise ParameterError("control", control, f"{DC.N_CTL - DC.N_CTL_PARAM} finite values")
            self._c[DC.N_CTL_PARAM:] = control
        if t_s is not None:
            if not (math.isfinite(t_s) and t_s >= 0.0):
                raise ParameterError("t_s", t_s, "a finite time >= 0 s")
            self._steps = int(round(t_s / self._cfg.sim.dt_s))
        self._s = state.copy()
        self._fault = ""
        self._refresh_outputs()
        if self._ax is not None:  # the depth reference stays (depths run on); the ROP window starts afresh
            self._depth_hist = [(self.t_s, self._deep_z())]

    def _whole_state(self, state: np.ndarray, axial: np.ndarray | None) -> np.ndarray:
        """set_state's whole kernel state from ``state`` (9 + 2N, or whole) and ``axial``: the string rebuilt first
        for the length a given axial block says it has (axial.AX_TAIL_NAMES; the characteristics scheme's cells
        follow it), the lines made from the elements when only the 9 + 2N entries are given, the current axial
        block when none is; checked finite and of the layout's size."""
        nt = self._n_torsional
        src = (None if axial is None else np.asarray(axial, dtype=float)) if state.shape == (nt,) else state
        if self._ax is not None and src is not None and src.ndim == 1 and src.shape[0] >= AX.N_AX_TAIL:
            added = AXS.added_pipe_m(src)
            if added != self._drilled:  # another string length
                most = _LENGTH_SPEC.hi - self._cfg.pipe.length_m  # the longest string pipe.length_m allows
                if not 0.0 <= added <= most:
                    raise ParameterError("state", added, f"an added pipe length in [0, {most:g}] m "
                                         f"(axial.AX_TAIL_NAMES: pipe.length_m + it <= {_LENGTH_SPEC.hi:g} m)")
                self._drilled = added
                self._build(self._cfg)
                nt = self._n_torsional
        size = self._wave_state_end if self._waves else (
            nt + (AX.state_size(int(self._p[R.P_NEL]), self._kc.bit.surface_cells) if self._ax is not None else 0))
        if state.shape == (nt,) and size > nt:
            parts = [state]
            if self._waves and np.isfinite(state).all():
                parts.append(D.waves_from_chain(state, self._p))  # the lines from the elements
            if self._ax is not None:
                na = self._axial_start
                tail = self._s[na:] if axial is None else np.asarray(axial, dtype=float)
                if tail.shape != (size - na,):
                    raise ParameterError("axial", axial, f"{size - na} finite values")
                parts.append(tail)
            state = np.concatenate(parts)
        if state.shape != (size,) or not np.isfinite(state).all():
            raise ParameterError("state", state, f"{nt} (or {size}) finite values")
        return state


_TORQUE_SPEC = spec_of(next(f for f in dataclasses.fields(DriveParams) if f.name == "torque_n_m"))
_LENGTH_SPEC = spec_of(next(f for f in dataclasses.fields(PipeParams) if f.name == "length_m"))


def _check_cmd(name: str, value: float, lo: float, hi: float, unit: str, hi_open: bool = False) -> None:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(name, value, f"a number in [{lo:g}, {hi:g}] {unit}") from None
    bad = not math.isfinite(v) or v < lo or v > hi or (hi_open and v >= hi)
    if bad:
        right = ")" if hi_open else "]"
        raise ParameterError(name, value, f"a finite value in [{lo:g}, {hi:g}{right} {unit}")


__all__ = ["Simulator", "Snapshot", "StepResult", "extended_state", "static_lateral_position"]
