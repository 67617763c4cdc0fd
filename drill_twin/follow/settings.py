"""Settings of the rig follower (``rig_follower`` node, ``drill-twin calibrate``), each defined once.

They are the ``follow.*`` keys: ROS parameters of the node (through ``drill_twin.ros.params_bridge``), and
``--set follow.key=value`` of ``drill-twin calibrate``. The model the follower runs (well, string, mud, bit) is an
ordinary twin :class:`drill_twin.core.params.Config`; its ``pipe.friction_open_hole`` is the prior mean of the friction
factor. Derivations of the defaults: docs/FOLLOW.md. No ROS here.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..core.errors import ParameterError
from ..core.settings import check_fields, replace_dotted, setting

NODE_NAME = "rig_follower"
PREFIX = "follow."


@dataclass(frozen=True)
class FollowSettings:
    """Ensemble, observation model and input handling of the follower."""

    members: int = setting(24, "-", 4, 512, "ensemble members (batch-engine strings stepped together)",
                           live=False)
    model_elements: int = setting(50, "-", 1, 500, "pipe elements of each member's distributed string (fewer "
                                  "than the twin's 100 for cost; 25 already sticks where 100 does not: "
                                  "docs/FOLLOW.md)", live=False)
    seed: int = setting(1, "-", 0, 2**31 - 1, "random seed of the ensemble's initial spread", live=False)
    friction_prior_std: float = setting(0.1, "-", 0.0, 1.0, "prior standard deviation of each friction factor "
                                        "(the prior mean is pipe.friction_open_hole of the model)", lo_open=True,
                                        live=False)
    friction_min: float = setting(0.02, "-", 0.0, 1.0, "lowest friction factor a member may take", live=False)
    friction_max: float = setting(0.6, "-", 0.01, 2.0, "highest friction factor a member may take (capped "
                                  "at start to what the members' RK4 step keeps stable)", live=False)
    friction_walk_per_sqrt_s: float = setting(0.003, "1/s^0.5", 0.0, 0.1, "random walk of the friction factors "
                                              "(lets them follow a slow change; keeps the ensemble alive)")
    friction_window_s: float = setting(10.0, "s", 0.0, 600.0, "the published friction factors are the ensemble's "
                                       "posterior means over this much data time, their band widened by the "
                                       "means' spread (longer than a stick-slip cycle: in stick-slip the update "
                                       "swings with the cycle; 0 = the latest; docs/FOLLOW.md 1)")
    friction_systematic_std: float = setting(0.008, "-", 0.0, 0.2, "systematic error added in quadrature to the "
                                             "friction band (unknown mud, rock and BHA; docs/FOLLOW.md)")
    speed_noise_rpm: float = setting(0.5, "rpm", 0.0, 100.0, "rotary-speed sensor noise: the members are driven by "
                                     "the measured speed, so it is added to the bit-speed band")
    torque_noise_fraction: float = setting(0.01, "-", 0.0, 1.0, "surface-torque sensor noise, fraction of the "
                                           "reading")
    torque_noise_floor_n_m: float = setting(100.0, "N*m", 1.0, 1e5, "surface-torque noise floor")
    model_error_fraction: float = setting(0.02, "-", 0.0, 1.0, "model error of the predicted surface torque, "
                                          "fraction of the reading (added to the sensor noise)")
    state_gain: float = setting(0.0, "-", 0.0, 1.0, "fraction of the Kalman increment applied to the members' "
                                "pipe and bit speeds (0: by selection only; 1: the full EAKF update, which tracks "
                                "stick-slip better but diverged in one case of ten; docs/FOLLOW.md 1)")
    resample_s: float = setting(3.0, "s", 0.0, 600.0, "every this long (data time) the worst-fitting members are "
                                "replaced by copies of the best (0 = never; docs/FOLLOW.md)")
    resample_fraction: float = setting(0.25, "-", 0.0, 0.5, "fraction of the members replaced at each resampling")
    smoother_lag_s: float = setting(2.0, "s", 0.0, 10.0, "the bit speed is estimated this long in the past, with "
                                    "the torque measured since (the surface sees the bit one wave travel, 1.6 s "
                                    "on 5000 m, later; 0 = a filter estimate of now)", live=False)
    bit_speed_method: str = setting("waves", "", doc="waves = the surface's speed and torque carried down the "
                                    "string's characteristics to the bit (needs follow.smoother_lag_s >= the wave "
                                    "travel time; the ensemble where data are missing) | ensemble = the members' "
                                    "mean (docs/FOLLOW.md 1)", choices=("waves", "ensemble"), live=False)
    bit_speed_window_s: float = setting(1.0, "s", 0.0, 10.0, "window of the edge-preserving mean over each of the "
                                        "surface's waves in the bit speed (removes the sensors' white noise, keeps "
                                        "the slip's fronts; the up wave's within what follow.smoother_lag_s leaves "
                                        "after the wave travel; 0 = none; docs/FOLLOW.md 1)", live=False)
    trip_max_rotary_speed_rad_s: float = setting(0.1, "rad/s", 0.0, 10.0, "below this rotary speed, with the bit "
                                                 "depth moving, the string trips and the hook load observes the "
                                                 "friction (docs/FOLLOW.md 1)")
    trip_min_speed_m_s: float = setting(0.05, "m/s", 0.001, 10.0, "the bit depth's rate that makes a trip "
                                        "(picking up: shallower; slacking off: deeper)")
    trip_rate_window_s: float = setting(1.0, "s", 0.05, 60.0, "the bit depth's rate is taken over this long")
    trip_min_s: float = setting(5.0, "s", 0.1, 600.0, "a trip's phase (picking up or slacking off) gives its mean "
                                "hook load once it lasted this long")
    trip_pair_max_s: float = setting(600.0, "s", 1.0, 86400.0, "a pick-up and a slack-off make a pair only if the "
                                     "earlier ended at most this long before the later (the string's length and "
                                     "the hole change between trips)")
    hook_noise_fraction: float = setting(0.01, "-", 0.0, 1.0, "hook-load sensor noise, fraction of the reading")
    hook_model_error_fraction: float = setting(0.02, "-", 0.0, 1.0, "the soft string's model error of a pick-up "
                                               "minus slack-off hook load, fraction of it (1.2 % against the axial "
                                               "twin, MODEL.md 9.7; docs/FOLLOW.md 1)")
    output_rate_hz: float = setting(10.0, "Hz", 1.0, 100.0, "rate of the estimates (the ensemble is stepped in "
                                    "slots of this period, whatever the data rate)", live=False)
    reorder_window_s: float = setting(0.5, "s", 0.0, 10.0, "samples are held this long (stamp time) to put "
                                      "out-of-order ones back in order; older arrivals are late and dropped")
    gap_s: float = setting(2.5, "s", 0.05, 600.0, "a surface-torque gap longer than this is reported (the "
                           "ensemble predicts through it, its band widening)")
    stale_s: float = setting(5.0, "s", 0.1, 3600.0, "inputs silent this long (wall time) are stale: the "
                             "estimates stop and /diagnostics says so")
    bit_depth_tolerance_m: float = setting(30.0, "m", 0.0, 1e4, "a measured bit depth this far from the model's "
                                           "pipe.length_m is reported")


def settings_from(overrides: dict[str, object] | None = None) -> FollowSettings:
    """``{"follow.members": "32", ...}`` (the ``follow.`` prefix optional) -> validated :class:`FollowSettings`."""
    items = {(k[len(PREFIX):] if k.startswith(PREFIX) else k): v for k, v in (overrides or {}).items()}
    return validate_follow(replace_dotted(FollowSettings(), items, prefix=PREFIX) if items else FollowSettings())


def validate_follow(s: FollowSettings) -> FollowSettings:
    """Range-check every field and the cross-field rule; return ``s`` or raise :class:`ParameterError`."""
    check_fields(s, PREFIX)
    if not s.friction_min < s.friction_max:
        raise ParameterError("follow.friction_min", s.friction_min, f"< follow.friction_max = {s.friction_max:g}")
    return s


def follower_yaml() -> str:
    """``config/rig_follower.yaml``: the rig_follower's params file (the twin's model settings and ``follow.*``)."""
    from ..config_io import annotated_yaml

    return annotated_yaml(section=f"/**/{NODE_NAME}", extra=FollowSettings())


__all__ = ["FollowSettings", "follower_yaml", "NODE_NAME", "PREFIX", "settings_from", "validate_follow"]
