"""The friction factor from the hook load while the string trips without rotation (docs/FOLLOW.md 1): the
torque-and-drag engineer's broomstick plot, as an observation of the follower's ensemble.

While the rotary stands still and the bit depth changes, the wall friction acts along the pipe: picking up it adds
to the weight, slacking off it takes from it. The soft-string model (torque_drag.tripping_hook_load, MODEL.md 4.3)
gives the hook load H(mu) of either direction. A single direction's hook load also carries the buoyed weight,
which the mud's density sets: 84 kg/m^3 of mud weight is 1.3 % of the string's weight, as much as 0.015 of friction
factor. The difference of a pick-up and a slack-off, H_up - H_down = twice the drag, does not carry it (to first
order), and is what is observed: each phase of one direction (at least follow.trip_min_s of samples with the bit
moving) gives its mean hook load; when a phase ends and the other direction has one that ended at most
follow.trip_pair_max_s before, the pair is one observation of the factor, each member predicting
H_up(mu) - H_down(mu) at its own factor (ensemble.Ensemble.update_friction). H is tabulated once per direction
over the factors' range (linear between 9 points: the drag is nearly linear in mu) at the model's string length,
the BHA's buoyed weight hanging off bottom and the cased factor at its prior. No ROS here.
"""
from __future__ import annotations

import math

import numpy as np

from ..core import distributed as D
from ..core.axial_string import axial_elements
from ..core.coupling import survey_for
from ..core.params import Config
from ..core.torque_drag import tripping_hook_load
from .settings import FollowSettings

GRID_POINTS = 9


class TrippingObserver:
    """Decides from the rig's rotary speed and bit depth whether the string trips (pick_up / slack_off) and
    predicts the hook load of each friction factor."""

    def __init__(self, cfg: Config, settings: FollowSettings, mu_lo: float, mu_hi: float, split: bool) -> None:
        """``split``: the factor estimated is the open hole's below the shoe, the cased one held at its prior
        (else the one factor of the whole string)."""
        self.cfg, self.settings, self.split = cfg, settings, split
        self._grid = np.linspace(mu_lo, mu_hi, GRID_POINTS)
        self._tables: dict[str, np.ndarray] = {}
        self._depth: tuple[float, float] | None = None  # (t, bit depth) of the last bit-depth sample
        self._depth_rate = math.nan  # [m/s], positive = going down
        self.direction = ""  # "pick_up", "slack_off" or "" (not tripping)
        self.samples = {"pick_up": 0, "slack_off": 0}  # hook loads taken while tripping
        self.pairs = 0  # observations made (pick-up / slack-off pairs)
        self._phase: list[tuple[float, float]] = []  # (t, hook load) of the current phase
        self._phase_dir = ""
        self.means: dict[str, tuple[float, float, int]] = {}  # direction -> (t_end, mean hook load [N], samples)

    def add_depth(self, t_s: float, depth_m: float) -> None:
        """A bit-depth sample [m]: its rate over at least follow.trip_rate_window_s sets the direction."""
        if self._depth is None:
            self._depth = (t_s, depth_m)
            return
        t0, d0 = self._depth
        if t_s - t0 >= self.settings.trip_rate_window_s:
            self._depth_rate = (depth_m - d0) / (t_s - t0)
            self._depth = (t_s, depth_m)

    def tripping(self, rotary_speed_rad_s: float) -> str:
        """The direction of the trip, or "" (turning, or the bit not moving faster than follow.trip_min_speed_m_s)."""
        s = self.settings
        rate = self._depth_rate
        if not math.isfinite(rate) or not abs(rotary_speed_rad_s) <= s.trip_max_rotary_speed_rad_s:
            self.direction = ""
        elif rate <= -s.trip_min_speed_m_s:
            self.direction = "pick_up"
        elif rate >= s.trip_min_speed_m_s:
            self.direction = "slack_off"
        else:
            self.direction = ""
        return self.direction

    def add_hook(self, t_s: float, hook_n: float, rotary_speed_rad_s: float) -> tuple[float, float] | None:
        """A hook-load sample [N]. Returns (measured H_up - H_down [N], its sensor noise [N]) when it ends a phase
        that completes a pair, else None."""
        direction = self.tripping(rotary_speed_rad_s)
        done = self._end_phase() if direction != self._phase_dir else None
        if direction:
            self._phase.append((t_s, hook_n))
            self._phase_dir = direction
            self.samples[direction] += 1
        return done

    def flush(self) -> tuple[float, float] | None:
        """End the current phase (the end of a log): its pair, if it completes one."""
        return self._end_phase()

    def _end_phase(self) -> tuple[float, float] | None:
        phase, direction = self._phase, self._phase_dir
        self._phase, self._phase_dir = [], ""
        if not direction or not phase or phase[-1][0] - phase[0][0] < self.settings.trip_min_s:
            return None
        loads = np.array([h for _, h in phase])
        self.means[direction] = (phase[-1][0], float(loads.mean()), loads.size)
        if len(self.means) < 2:
            return None
        (t_up, up, n_up), (t_down, down, n_down) = self.means["pick_up"], self.means["slack_off"]
        if abs(t_up - t_down) > self.settings.trip_pair_max_s:
            return None
        noise = self.settings.hook_noise_fraction * math.hypot(up / math.sqrt(n_up), down / math.sqrt(n_down))
        self.pairs += 1
        return up - down, noise

    def drag_difference(self, mu: np.ndarray) -> np.ndarray:
        """The soft string's H_up - H_down [N] at the open-hole factors ``mu`` (members,)."""
        return self.hook_load("pick_up", mu) - self.hook_load("slack_off", mu)

    def obs_std(self, difference_n: float, noise_n: float) -> float:
        """Observation error [N] of a measured H_up - H_down: the phases' sensor noise and the soft string's
        model error (follow.hook_model_error_fraction of the difference)."""
        return math.hypot(noise_n, self.settings.hook_model_error_fraction * abs(difference_n))

    def hook_load(self, direction: str, mu: np.ndarray) -> np.ndarray:
        """The soft string's hook load [N] of ``direction`` at the open-hole factors ``mu`` (members,)."""
        table = self._tables.get(direction)
        if table is None:
            table = self._tables[direction] = self._table(direction)
        return np.interp(mu, self._grid, table)

    def _table(self, direction: str) -> np.ndarray:
        cfg = self.cfg
        p = cfg.pipe
        el = D.string_elements(cfg)
        bha = axial_elements(cfg, el.depth_m, p.length_m / cfg.string.elements).bha_gravity_n
        survey = survey_for(cfg)
        kw = dict(bottom_tension_n=bha, mu_cased=p.friction_cased if self.split else None,
                  casing_shoe_md_m=cfg.well.casing_shoe_md_m,
                  pipe_od_m=p.od_m, pipe_id_m=p.id_m, joint_length_m=p.joint_length_m,
                  steel_density_kg_m3=p.density_kg_m3, mud_density_kg_m3=cfg.well.mud_density_kg_m3)
        return np.array([tripping_hook_load(survey, direction=direction, mu=float(m), **kw) for m in self._grid])


__all__ = ["GRID_POINTS", "TrippingObserver"]
