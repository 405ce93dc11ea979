"""The typed ``controller`` config section: the action-deviation signal, the gains and the loop.

Plain dataclasses (no Hydra, no OmegaConf): ``pact.config.registry`` registers them in Hydra's
ConfigStore, so a misspelt key or a wrong type fails while composing, and ``validate_config``
builds them (``OmegaConf.to_object``), which runs the range checks of ``__post_init__``. The
defaults are the paper's (``pact.common.paper``, Table I from ``pact.control.profiles``); the YAML
files under ``conf/controller/`` only pick the schema, the profiles and the name. Code that runs the
loop reads the resolved mapping (``gain_controller_from_config``, ``RuntimeConfig.from_mapping``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from pact.common import paper
from pact.control.deviation import DEFAULT_EPS
from pact.control.profiles import NUM_JOINTS, TABLE_I
from pact.control.signals import ALPHA_MAPS, SIGNAL_KINDS

CONTROLLER_KINDS = ("adaptive", "fixed")
EXECUTE_MODES = ("sample", "prior_mean")  # controller.execute: the chunk that drives the robot
# controller.inference_runtime: the runtimes pact.model.graph can run the sampling pass on, and
# ``auto`` (the default): OpenVINO float32 where it is installed and matches torch, else torch.
INFERENCE_RUNTIMES = ("auto", "torch", "onnxruntime", "openvino", "openvino_bf16")
# FR3 joint torque limits (N m), J1..J7: an external torque estimate beyond them is a sensor fault.
FR3_TORQUE_LIMITS = (87, 87, 87, 87, 12, 12, 12)


def _fail(key: str, value: object, rule: str) -> None:
    raise ValueError(f"controller.{key}={value!r}: {rule}")


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


# Lists of numbers are typed list[Any]: OmegaConf 2.3 iterates a list of int | float elements as
# its nodes (list(cfg.k) would hold UnionNode objects), and list[float] would turn Table I's
# printed integers into floats (another composed config, another eval hash). __post_init__ and
# check() test the elements instead.


@dataclass
class ProfileConfig:
    """One row pair of Table I (``controller/profile/<name>`` in the ConfigStore).

    Args:
        name: the profile's name in Table I (low | medium | high, or a new one).
        k: joint stiffness K, J1..J7 (N m/rad; paper: Table I).
        d: joint damping D, J1..J7 (N m s/rad; paper: Table I).
    """

    name: str = "medium"
    k: list[Any] = field(default_factory=lambda: list(TABLE_I["medium"]["K"]))
    d: list[Any] = field(default_factory=lambda: list(TABLE_I["medium"]["D"]))

    def check(self, where: str) -> None:
        for key in ("k", "d"):
            values = getattr(self, key)
            if len(values) != NUM_JOINTS or not all(_is_number(v) and v >= 0 for v in values):
                _fail(f"{where}.{key}", list(values),
                      f"expected {NUM_JOINTS} finite per-joint gains >= 0")


def profile_config(name: str) -> ProfileConfig:
    """Table I's ``name`` profile as a config node (the numbers of ``pact.control.profiles``)."""
    gains = TABLE_I[name]
    return ProfileConfig(name=name, k=list(gains["K"]), d=list(gains["D"]))


def _check_ordered(low: ProfileConfig, high: ProfileConfig, low_key: str, high_key: str) -> None:
    for key in ("k", "d"):
        for joint, (a, b) in enumerate(zip(getattr(low, key), getattr(high, key))):
            if a > b:
                _fail(f"{low_key}.{key}[{joint}]", a, f"above controller.{high_key}.{key}[{joint}]"
                      f"={b}: the compliant profile must not be stiffer")


@dataclass
class RatesConfig:
    """The loop's clocks.

    Args:
        obs_hz: observation / action step rate (Hz; paper: 30).
        control_hz: joint impedance controller rate (Hz; paper: 500).
    """

    obs_hz: int | float = paper.OBS_HZ
    control_hz: int | float = paper.CONTROL_HZ

    def __post_init__(self) -> None:
        for key in ("obs_hz", "control_hz"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0):
                _fail(f"rates.{key}", value, "must be a positive rate in Hz")


@dataclass
class EnsembleConfig:
    """ACT-style temporal ensembling of the control candidates.

    Args:
        window: steps of each control candidate kept (steps; paper: 30, 1 s).
        decay: m in w_i = exp(-m i), i = 0 the oldest prediction (paper: 0.25).
        max_predictions: most predictions that can cover one step (paper: N_buf = 8).
    """

    window: int = paper.ENSEMBLE_WINDOW
    decay: float = paper.ENSEMBLE_DECAY
    max_predictions: int = paper.ENSEMBLE_MAX_PREDICTIONS

    def __post_init__(self) -> None:
        for key in ("window", "max_predictions"):
            if getattr(self, key) < 1:
                _fail(f"ensemble.{key}", getattr(self, key), "must be >= 1")


@dataclass
class SafetyConfig:
    """Fault detection and handling of the policy runtime (not in the paper).

    Args:
        hold_on_fault: on a fault, hold the last valid target (and slew to the low gains).
        late_after_steps: a result applied more than this many steps late is a fault (null: off).
        black_image_max: a uint8 frame whose brightest pixel is <= this is black (null: off).
        frozen_image_steps: identical consecutive frames that count as frozen (0: off; harness
            v1's camera renders a still scene identically, a real camera does not; harness v2's
            frames carry sensor noise, sim.camera.noise_std, and v2 sets 5).
        external_torque_limit: |tau_ext| beyond this is a sensor fault (N m; FR3's torque limits).
    """

    hold_on_fault: bool = True
    late_after_steps: int | None = None
    black_image_max: int | None = 8
    frozen_image_steps: int = 0
    external_torque_limit: list[Any] | None = field(
        default_factory=lambda: list(FR3_TORQUE_LIMITS))

    def __post_init__(self) -> None:
        if self.late_after_steps is not None and self.late_after_steps < 0:
            _fail("safety.late_after_steps", self.late_after_steps, "must be >= 0 or null")
        if self.frozen_image_steps < 0:
            _fail("safety.frozen_image_steps", self.frozen_image_steps, "must be >= 0")
        limit = self.external_torque_limit
        if limit is not None and (len(limit) not in (1, NUM_JOINTS)
                                  or not all(_is_number(v) and v > 0 for v in limit)):
            _fail("safety.external_torque_limit", list(limit),
                  f"expected 1 or {NUM_JOINTS} positive numbers, or null")


@dataclass
class ControllerConfig:
    """What every controller shares: the action-deviation signal and the runtime loop.

    Args:
        name: the condition's controller name (adaptive | fixed_low | fixed_medium | fixed_high).
        kind: adaptive (stiffness from the signal) | fixed (Table I gains, the signal only logged).
        sigma_min: lower bound of the smoothed signal; eval uses the policy's calibration.json
            instead (normalised action units; paper: 0.061).
        sigma_max: upper bound of the smoothed signal, likewise (paper: 0.216).
        gamma: EMA smoothing factor in (0, 1] (paper: 0.1).
        dalpha_max: slew limit of alpha per control tick (per 2 ms tick; paper: 0.005).
        w_start: offset weight at chunk offset kappa = 0 (paper: 0.1).
        w_end: offset weight at kappa = k (paper: 0.9).
        eps: added to the sample variance inside the square root (paper eq. 8: 1e-8).
        signal: what sets alpha (pact.control.signals): ``action_deviation`` (the spread of the
            M chunks, the paper) or ``external_torque`` (||tau_ext||, the force heuristic);
            sigma_min / sigma_max are in that signal's units.
        alpha_map: ``linear`` (alpha = 1 - sigma_norm, the paper) or ``hysteresis`` (compliant
            at sigma_max, stiff again at ``hysteresis_low``).
        hysteresis_low: the hysteresis band's lower edge in sigma_norm units (0.5: halfway
            between the calibrated thresholds, fixed before any evaluation; sigma_min itself is
            a zeroed force's resting floor, which a held box never returns to).
        num_samples: M latent samples per inference; they drive the signal (paper: 10).
        execute: which chunk drives the robot: ``sample`` (sample 0 of the M, the paper) or
            ``prior_mean`` (decoded at z = mu_p, one extra decoder row; all M samples still drive
            the signal; issue 15's test of execution noise). Same for a deterministic policy.
        inference_every: observation steps between inference events (paper: 4, 7.5 Hz).
        inference_runtime: what runs the policy's sampling pass: ``auto`` (the default:
            ``openvino`` where it is installed and its graph gives torch's chunks within
            pact.model.graph.AUTO_TOLERANCE on a probe observation, else ``torch``; the choice is
            recorded in results.json's ``inference_runtime`` and printed once), ``torch`` (the
            paper's PyTorch, the reference) or an exported float32 graph on ``onnxruntime`` /
            ``openvino``
            (pact/model/graph.py; the same latents, chunks within about 1e-6 rad; issue 31);
            ``openvino_bf16``: the same graph under OpenVINO's bf16 precision hint (chunks move
            by 5-10 mrad; measured in closed loop, docs/results/speed.md).
        dispatch_every: steps per dispatched segment of ensembled targets (paper: 12, 400 ms).
        rates: the loop's clocks (RatesConfig).
        ensemble: temporal ensembling (EnsembleConfig).
        safety: fault detection and handling (SafetyConfig).
    """

    name: str = "adaptive"
    kind: str = "adaptive"
    sigma_min: float = paper.SIGMA_MIN
    sigma_max: float = paper.SIGMA_MAX
    gamma: float = paper.GAMMA
    dalpha_max: float = paper.DALPHA_MAX
    w_start: float = paper.W_START
    w_end: float = paper.W_END
    eps: float = DEFAULT_EPS
    signal: str = "action_deviation"
    alpha_map: str = "linear"
    hysteresis_low: float = 0.5
    num_samples: int = paper.NUM_SAMPLES
    execute: str = "sample"
    inference_every: int = paper.INFERENCE_EVERY
    inference_runtime: str = "auto"
    dispatch_every: int = paper.DISPATCH_EVERY
    rates: RatesConfig = field(default_factory=RatesConfig)
    ensemble: EnsembleConfig = field(default_factory=EnsembleConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)

    def __post_init__(self) -> None:
        if self.kind not in CONTROLLER_KINDS:
            _fail("kind", self.kind, f"expected one of {CONTROLLER_KINDS}")
        for key in ("sigma_min", "sigma_max", "w_start", "w_end"):
            if not math.isfinite(getattr(self, key)):
                _fail(key, getattr(self, key), "must be finite")
        if self.sigma_max <= self.sigma_min:
            _fail("sigma_max", self.sigma_max, f"must be greater than sigma_min={self.sigma_min}")
        if not 0.0 < self.gamma <= 1.0:
            _fail("gamma", self.gamma, "the EMA smoothing factor must be in (0, 1]")
        if not 0.0 < self.dalpha_max <= 1.0:
            _fail("dalpha_max", self.dalpha_max, "must be in (0, 1] per control tick")
        if min(self.w_start, self.w_end) < 0 or self.w_start + self.w_end <= 0:
            _fail("w_start", self.w_start, f"w_start and w_end (={self.w_end}) must be >= 0 "
                  "and not both 0")
        if not (self.eps > 0 and math.isfinite(self.eps)):
            _fail("eps", self.eps, "must be a small positive number")
        if self.signal not in SIGNAL_KINDS:
            _fail("signal", self.signal, f"expected one of {SIGNAL_KINDS}")
        if self.alpha_map not in ALPHA_MAPS:
            _fail("alpha_map", self.alpha_map, f"expected one of {ALPHA_MAPS}")
        if not 0.0 <= self.hysteresis_low < 1.0:
            _fail("hysteresis_low", self.hysteresis_low, "must be in [0, 1)")
        if self.execute not in EXECUTE_MODES:
            _fail("execute", self.execute, f"expected one of {EXECUTE_MODES}")
        if self.inference_runtime not in INFERENCE_RUNTIMES:
            _fail("inference_runtime", self.inference_runtime,
                  f"expected one of {INFERENCE_RUNTIMES}")
        for key in ("num_samples", "inference_every", "dispatch_every"):
            if getattr(self, key) < 1:
                _fail(key, getattr(self, key), "must be >= 1")
        if self.dispatch_every > self.ensemble.window:
            _fail("dispatch_every", self.dispatch_every,
                  f"exceeds ensemble.window={self.ensemble.window}: a segment would reach past "
                  "every stored prediction")


@dataclass
class AdaptiveControllerConfig(ControllerConfig):
    """Proposed: K, D blended between ``low`` and ``high`` by the signal (``base_adaptive``).

    Args:
        alpha0: initial blend, 1 = high stiffness (paper: 1.0).
        low: the compliant profile (paper: Table I low).
        high: the stiff profile (paper: Table I high).
    """

    alpha0: float = paper.ALPHA0
    low: ProfileConfig = field(default_factory=lambda: profile_config("low"))
    high: ProfileConfig = field(default_factory=lambda: profile_config("high"))

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.kind != "adaptive":
            _fail("kind", self.kind, "the adaptive schema (base_adaptive) needs kind adaptive")
        if not 0.0 <= self.alpha0 <= 1.0:
            _fail("alpha0", self.alpha0, "must be in [0, 1]")
        self.low.check("low")
        self.high.check("high")
        _check_ordered(self.low, self.high, "low", "high")


@dataclass
class FixedControllerConfig(ControllerConfig):
    """Ablation / FACTR / expert: fixed ``gains``; on a fault they slew to ``fail_safe`` and back
    (``base_fixed``). sigma_min / sigma_max only scale the logged sigma_norm.

    Args:
        gains: the fixed profile (paper: Table I medium for Ablation and FACTR).
        fail_safe: the profile a fault slews to (Table I low; null: stay at gains).
    """

    name: str = "fixed_medium"
    kind: str = "fixed"
    gains: ProfileConfig = field(default_factory=lambda: profile_config("medium"))
    fail_safe: ProfileConfig | None = field(default_factory=lambda: profile_config("low"))

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.kind != "fixed":
            _fail("kind", self.kind, "the fixed schema (base_fixed) needs kind fixed")
        self.gains.check("gains")
        if self.fail_safe is not None:
            self.fail_safe.check("fail_safe")
            _check_ordered(self.fail_safe, self.gains, "fail_safe", "gains")
