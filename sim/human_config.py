"""Typed config of the simulated partner (`human`, sim/human.py): the only defaults.

Split from sim/config.py (which re-exports every class here, so `from sim.config import
HumanConfig` keeps working). The defaults are partner model v1, bit for bit; each v2 behaviour is
off at its default and switched on by conf/human/v2.yaml. Every number carries its source or its
reasoning beside it (order-of-magnitude estimates say so); all were fixed before any learned
policy was evaluated on the model they belong to (issues 3 and 14).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from sim.config_loader import ConfigError, check, floats

INTENDED_PATHS = ("box", "plan")  # v1 | v2: see HandConfig.intended_path
# v1 | v2 | v3: see HandConfig.escalation_limits
ESCALATION_LIMITS = ("none", "grip_floor_and_goal", "hold_target")


@dataclass
class HumanDistributions:
    """Per-trial ranges [low, high] of the partner; each trial draws every value uniformly with
    its seed (sim.human.sample_human_params), in this field order: reordering changes every
    trial's partner."""

    # --- timing
    squeeze_start_delay_s: list[float] = floats(0.0, 0.3)  # s: closes its palm once it sees the pad
    lift_delay_s: list[float] = floats(-0.1, 0.2)  # s: lifting "together": onset jitter ~0.1-0.2 s
    lift_duration_s: list[float] = floats(1.3, 1.8)  # s: a 15 cm lift of a light box, relaxed pace
    # s lifted and still before leading (paper: a pause, then the direction; puts the onset at
    # steps ~195-255)
    pause_s: list[float] = floats(1.0, 3.0)
    # s: a 20-30 cm hand move at a relaxed pace (minimum jerk; peak speed 0.11-0.22 m/s)
    transport_duration_s: list[float] = floats(2.5, 4.0)
    # m the partner's hand means to be ahead of the box while leading: 2-3.5 cm, i.e. a lead
    # force of K_arm x lead = 6-21 N (people lead a shared load with a few to ~20 N).
    lead_distance: list[float] = floats(0.02, 0.035)
    # --- the arm
    # N/m: hand endpoint stiffness of a relaxed-to-moderately-braced arm in front of the body: a
    # few hundred N/m (Mussa-Ivaldi et al. 1985; Burdet et al. 2001: 200-800 N/m).
    arm_stiffness: list[float] = floats(300.0, 600.0)
    # N s/m: endpoint viscosity 5-30 N s/m (Tsuji et al. 1995); with the 1 kg hand zeta 0.2-0.7.
    arm_damping: list[float] = floats(10.0, 25.0)
    # --- the grip
    # N, base squeeze N_0: pressing a 0.1 kg sponge box between palm and pad: about 10 N. The
    # weight needs ~0.5 N per face at mu 1; people squeeze far more with an unfamiliar partner.
    squeeze: list[float] = floats(8.0, 14.0)
    # N: grip-load coupling raises the squeeze with the lateral load; a palm pressing a sponge box
    # sideways goes up to 30-45 N before the sponge buckles and the press gets uncomfortable.
    squeeze_max: list[float] = floats(30.0, 45.0)
    # Safety margin of grip over the load ratio at which the grip gives way (slip or yaw, see
    # sim/human.py): 1.2-1.6 (Johansson & Westling 1984: grip exceeds the slip force by 10-40 %
    # with the fingers; a little more with the palm and a partner who moves).
    grip_safety_margin: list[float] = floats(1.2, 1.6)
    # --- the push
    # N, the arm's force (spring + escalation) is capped here: what one arm pushes or drags with,
    # standing, before the partner concludes the box is stuck: tens of N up to about a hundred
    # (one-handed pushes of 60-120 N are exerted readily against a resisting object; maximal ones
    # are 150-250 N). Sideways the grip gives way long before this; forward only the robot resists.
    push_cap: list[float] = floats(60.0, 120.0)
    # N/s: when the box does not follow, people push harder: a deliberate ramp of 10-30 N/s (far
    # below the rate of maximal force development, hundreds of N/s).
    escalation_rate: list[float] = floats(10.0, 30.0)
    # s of patience: how long the box may lag before the partner insists. Haptic reaction times
    # are 0.15-0.3 s and a partner is given a moment more to respond: 0.5-1.0 s.
    escalation_delay_s: list[float] = floats(0.5, 1.0)
    # N per axis: physiological tremor, 8-12 Hz, a fraction of a newton at these forces.
    tremor_std: list[float] = floats(0.1, 0.5)

    def __post_init__(self) -> None:
        check(self, ranges=tuple(f.name for f in dataclasses.fields(self)))


@dataclass
class HumanV2Distributions:
    """Per-trial ranges [low, high] added by partner v2. They are drawn from their own seed
    stream (sim.human.sample_human_params), after and apart from v1's draws, so a v1 trial draws
    exactly what it drew before. The defaults switch the behaviours off (v1)."""

    # s for the lead to build: the partner's lead allowance (how far its hand leads its plan,
    # sim/partner_plan.py) grows over this time (minimum jerk), so on a box that has not moved
    # yet the lead force K_arm L(t) rises over it. 0: at once (v1 has no separate lead; its lead
    # rides on the plan's minimum-jerk start). v2: 0.3-1.5 s. Order-of-magnitude estimate: a
    # brisk deliberate push reaches its level in 0.1-0.3 s (isometric force pulses), a smooth,
    # tentative lead toward an unfamiliar partner over a second or more. With the lead sizes it
    # spreads the time until a still box feels 2 N over 0.08-0.57 s (v1: 0.29-0.57 s).
    lead_ramp_s: list[float] = floats(0.0, 0.0)
    # Co-contraction factor: K_eff <= this x K_arm under sustained conflict. 1: none (v1).
    # v2: 2-3. People stiffen the arm by co-contraction against unstable or conflicting loads
    # (Burdet et al. 2001, Nature 414: endpoint stiffness roughly doubled along the unstable
    # direction; Franklin et al. 2003, J Neurosci 23; Gomi & Osu 1998: co-contraction raises
    # endpoint stiffness about 2-3 fold); "a few times" is the order of magnitude.
    cocontraction_gain: list[float] = floats(1.0, 1.0)

    def __post_init__(self) -> None:
        check(self, ranges=tuple(f.name for f in dataclasses.fields(self)))
        if self.lead_ramp_s[0] < 0 or self.cocontraction_gain[0] < 1:
            raise ConfigError("HumanV2Distributions", f"={dataclasses.asdict(self)}: need "
                              "lead_ramp_s >= 0 and cocontraction_gain >= 1")


@dataclass
class TransportDistance:
    """m the partner means to carry the box (its plan), [low, high]."""

    forward: list[float] = floats(0.18, 0.22)  # success at 0.15 m; the workspace ends at ~0.22 m
    default: list[float] = floats(0.24, 0.30)  # left, right (and backward in v1): success 0.20 m
    # m, backward (toward the partner): success at 0.20 m. v1: 0.24-0.30 (the default's range).
    # v2: 0.21-0.225: a person asked for "at least 20 cm" goes 1-2.5 cm past it. Backward the
    # arm stretches out (pad 0.78 m from the base at 0.23 m): along the expert's IK path
    # (sim/kinematics.py, box at its nominal place) the translational Jacobian's smallest
    # singular value falls from 0.21 (lifted pose) to 0.099 at 0.20 m, 0.068 at 0.225 m, 0.042
    # at 0.24 m, and the IK misses by 4 mm at 0.25 m, 14 mm at 0.26 m, 53 mm at 0.30 m. Over the
    # v2 range with the box's +-1 cm jitter: IK error <= 0.1 mm, sigma_min >= 0.052 (v1: 63 mm,
    # 0.031). Forward, left and right keep sigma_min >= 0.167 to their plans' ends.
    backward: list[float] = floats(0.24, 0.30)

    def __post_init__(self) -> None:
        check(self, ranges=("forward", "default", "backward"))

    def for_direction(self, direction: str) -> list[float]:
        if direction == "forward":
            return self.forward
        return self.backward if direction == "backward" else self.default


@dataclass
class HandConfig:
    """The partner's palm plate and the constants of its grip and arm (sim.human.Partner)."""

    # m: palm plate, thickness x width (palm with the fingers spread sideways) x height (clears
    # the desk at the start)
    size: list[float] = floats(0.025, 0.12, 0.13)
    mass: float = 1.0  # kg: effective endpoint mass of the human arm (1-2 kg)
    # skin on sponge (skin friction is high on soft porous material, 1.0-1.5); with the box's
    # 1.0 the pair's mu
    lateral_friction: float = 1.2
    hover_gap: float = 0.01  # m off the face before the squeeze starts
    squeeze_ramp_s: float = 0.5  # s to close in and build the squeeze
    grip_time_constant_s: float = 0.05  # s: grip follows load with ~50 ms lag (anticipatory)
    # N m/rad: a braced wrist holding the palm flat on the box: 10-30 (relaxed 5-10; Gielen &
    # Houk 1984, Milner & Cloutier 1998); it keeps the palm's edge pressure, which holds the yaw.
    wrist_stiffness: float = 20.0
    wrist_damping: float = 0.3  # N m s/rad (zeta ~0.6 for the palm's yaw inertia)
    # N of squeeze the grip needs per N of lateral load before it gives way, as a person learns
    # it within the first lift. Measured in this world (tests/sim/test_sim_grip.py): the slab
    # holds ~1.05 N/N at a 10 N squeeze, 0.83 at 20 N, 0.6 at 40 N; 1.2 fits the 10-25 N range
    # of cooperative carrying. The safety margin above multiplies it.
    slip_load_ratio: float = 1.2
    # m the box may lag the plan before the partner pushes harder (above the lead distance: a
    # box that trails the plan by about the lead is following); intended_path "box" only
    escalation_tolerance: float = 0.05
    # N: least palm pressure a person keeps on a held object while easing off to lead backward:
    # 3 N holds the 0.1 kg box (0.5 N per face) with a wide margin.
    grip_floor: float = 3.0
    # --- partner v2 (each off at its default)
    # What the hand's intended path p_int follows. "box" (v1): min(planned, achieved + lead), it
    # follows the box, also backward. "plan" (v2): the partner's own plan in the world frame,
    # time-warped: its progress waits while the box is a lead behind and never runs backward,
    # so any deviation (a box driven the wrong way, sideways) stretches K_arm (sim/partner_plan).
    # People hold a planned hand path by impedance about it (Mussa-Ivaldi et al. 1985; Burdet et
    # al. 2001) and wait for a shared load rather than follow it back.
    intended_path: str = "box"
    # m, "plan" only: the box lags (the partner is waiting) while it trails the plan by more
    # than the lead allowance less this; 3 mm is far above the box's tremor jitter (< 0.5 mm)
    # and below the smallest lead (15 mm), so a box that keeps the plan moving is not lagging.
    stall_slack: float = 0.003
    # What bounds the escalation e(t). "none" (v1): it grows whenever the box lags, also past
    # the goal, and backward it pulls the palm off the box. "grip_floor_and_goal" (v2): its pull
    # along +x respects the grip floor like the spring's (backward the partner never lets go on
    # purpose), and it stops once the plan is complete or the box reached the instructed success
    # distance (the partner knows its goal: sim.task's success distance).
    # "hold_target" (v3): the grip floor as v2, and the partner insists on where it means the box
    # to be, read from where the box is now: during its plan while the box lags it or drifts off
    # its line by more than `hold_tolerance`, and after its plan while the box is more than
    # `hold_tolerance` from the plan's end point; the escalation then pushes toward that point
    # (any direction, within what a palm can: push-only, friction, pressing harder). A partner
    # who placed a box holds it there (issue 29: v2's partner stopped at the success distance).
    escalation_limits: str = "none"
    # m ("hold_target" only): how far the box may sit from where the partner means it before it
    # insists: 3 cm, the "few cm" of cocontraction_threshold below, above the hand's own
    # position sense on a held object (about 1-2 cm in the horizontal plane: van Beers, Sittig &
    # Denier van der Gon, Exp Brain Res 122, 1998, "The precision of proprioceptive position
    # sense").
    hold_tolerance: float = 0.03
    # s between a change of the palm's tangential load and the grip's response. 0 (v1, v2): the
    # grip follows at once (anticipatory, as for self-generated loads). v3: 0.075 s: the load
    # here comes from the robot, unpredictable to the partner, and grip responses to unexpected
    # load changes start 60-90 ms after them (Johansson & Westling, Exp Brain Res 71, 1988;
    # Cole & Abbs, J Neurophysiol 60, 1988), then rise with grip_time_constant_s.
    grip_latency_s: float = 0.0
    # m: co-contraction starts when the hand is pushed off its plan beyond its own lead (behind
    # the intended point by more than the lead, or off its line: sim/partner_plan.py) by more
    # than this for longer than cocontraction_delay_s. "A few cm" (issue 14): above what a
    # correct follower leaves (measured with the expert on v2: <= 1.7 cm while the two lifts are
    # out of step, <= 1.2 cm off the line while following), below the 5 cm of wrong way that
    # ends a trial (sim.task).
    cocontraction_threshold: float = 0.03
    # s of sustained conflict before the arm stiffens: a haptic reaction time, 0.15-0.3 s (the
    # same basis as the patience above); long-latency responses to a stretch start at 50-100 ms.
    cocontraction_delay_s: float = 0.2
    # s, time constant of the stiffening: muscle activation to force, 50-150 ms (twitch
    # contraction times of arm muscles); 0.15 s, an order-of-magnitude estimate.
    cocontraction_rise_s: float = 0.15
    # s, time constant of relaxing once the conflict ends: people stay braced a while, slower
    # than they brace; 0.5 s, an order-of-magnitude estimate.
    cocontraction_relax_s: float = 0.5

    def __post_init__(self) -> None:
        check(self, vectors={"size": 3}, non_negative=("grip_latency_s",), positive=(
            "mass", "lateral_friction", "squeeze_ramp_s", "grip_time_constant_s",
            "wrist_stiffness", "wrist_damping", "slip_load_ratio", "escalation_tolerance",
            "grip_floor", "stall_slack", "hold_tolerance", "cocontraction_threshold",
            "cocontraction_delay_s", "cocontraction_rise_s", "cocontraction_relax_s"))
        for name, allowed in (("intended_path", INTENDED_PATHS),
                              ("escalation_limits", ESCALATION_LIMITS)):
            if getattr(self, name) not in allowed:
                raise ConfigError(f"HandConfig.{name}",
                                  f"={getattr(self, name)!r}: expected one of {allowed}")


@dataclass
class HumanConfig:
    """Human partner model (sim/human.py); these defaults are model v1. Fixed before any learned
    policy was evaluated; a later change is a new model (conf/human/v2.yaml, ...) with its reason
    in the commit, and results name the model they ran under."""

    name: str = "v1"
    distributions: HumanDistributions = field(default_factory=HumanDistributions)
    transport_distance: TransportDistance = field(default_factory=TransportDistance)
    tremor_band_hz: list[float] = floats(8.0, 12.0)  # Hz, the tremor's frequencies [low, high]
    hand: HandConfig = field(default_factory=HandConfig)
    distributions_v2: HumanV2Distributions = field(default_factory=HumanV2Distributions)

    def __post_init__(self) -> None:
        check(self, ranges=("tremor_band_hz",))
