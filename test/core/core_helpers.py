"""Shared helpers for the core tests (no ROS)."""
from __future__ import annotations

from drill_twin.config_io import load_config
from drill_twin.core.params import SEED_MODEL, TABLE1_WOB_N, TORSIONAL_MODEL, Config
from drill_twin.core.settings import replace_dotted


def load_torsional(path=None, overrides=None) -> Config:
    """config_io.load_config of the torsional twin (params.TORSIONAL_MODEL: the WOB imposed at the bit, Eq. 14, no
    axial string) at Table 1's WOB, for the tests of the torsion; ``overrides`` win."""
    return load_config(path, overrides={**TORSIONAL_MODEL, "bit.wob_n": TABLE1_WOB_N, **(overrides or {})})


def make_config(**dotted) -> Config:
    """Config() of the seed's lumped model (SEED_MODEL), from rest, with dotted-key overrides, e.g.
    make_config(**{"bit.wob_n": 3e4}); pass {"string.model": "distributed"} for the distributed string."""
    base = {"well.survey": "", "pipe.torque_loss_n_m": 0.0, "sim.initial_state": "rest", **SEED_MODEL}
    base.update(dotted)
    return replace_dotted(Config(), base)


def conservative(**dotted) -> Config:
    """No damping, no friction, no bit torque, no pipe friction: the energy-conserving limit."""
    base = {
        "bha.drag_coeff": 0.0, "well.mud_viscosity_pa_s": 0.0, "contact.damping_n_s_m": 0.0,
        "contact.mu_static": 0.0, "contact.mu_dynamic": 0.0, "bit.b0_m": 0.0, "drive.rotary_speed_rpm": 0.0,
    }
    base.update(dotted)
    return make_config(**base)




def energy_drift(sim, energy, checks: int, steps_per_check: int) -> tuple[int, float]:
    """Step ``sim`` ``checks`` times by ``steps_per_check``; return (wall impacts seen, largest |E - E0| / |E0|)
    of ``energy(sim)``."""
    e0 = energy(sim)
    impacts, was_in, worst = 0, False, 0.0
    for _ in range(checks):
        assert sim.step(steps_per_check).ok
        inside = sim.snapshot()["in_contact"] > 0
        impacts += inside and not was_in
        was_in = inside
        worst = max(worst, abs(energy(sim) - e0) / abs(e0))
    return impacts, worst
