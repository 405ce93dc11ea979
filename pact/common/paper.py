"""The paper's reference numbers, in one place (``/work/shared/paper.tex``; FACTR's where it adopts
FACTR's). Plain constants, no imports: any layer may read them.

Two kinds of use: the typed configs take their defaults from here (``pact/control/config.py``,
``pact/model/config.py``, ``pact/config/stages.py``), and the report and bench quote them beside
what a run measured. Table I (the stiffness and damping gains) is code, not only a reference, and
lives in ``pact.control.profiles``.
"""

from __future__ import annotations

# ---- Table II: success per direction, (successes, trials), in the paper's column order -------
TABLE_II_DIRECTIONS = ("forward", "backward", "left", "right")
TABLE_II: dict[str, dict[str, tuple[int, int]]] = {
    "proposed": {"forward": (14, 15), "backward": (15, 15), "left": (14, 15), "right": (14, 15)},
    "ablation": {"forward": (10, 15), "backward": (14, 15), "left": (14, 15), "right": (12, 15)},
    "factr": {"forward": (4, 15), "backward": (13, 15), "left": (12, 15), "right": (12, 15)},
}
# The "Avg. Rate" column as printed (57/60 = 0.95, 50/60 = 0.833, 41/60 = 0.683).
TABLE_II_AVERAGE = {"proposed": 0.95, "ablation": 0.83, "factr": 0.69}

# ---- sigma_min / sigma_max: calibrated on 10 validation trials with 10 % / 40 % margins ------
SIGMA_MIN = 0.061
SIGMA_MAX = 0.216
SIGMA_THRESHOLDS = {"sigma_min": SIGMA_MIN, "sigma_max": SIGMA_MAX}
CALIBRATION_EPISODES = 10  # validation trials the thresholds were read from
CALIBRATION_MIN_MARGIN = 0.10  # subtracted from the mean of per-trial minima
CALIBRATION_MAX_MARGIN = 0.40  # subtracted from the mean of per-trial maxima
CALIBRATION_MARGINS = {"min_margin": CALIBRATION_MIN_MARGIN, "max_margin": CALIBRATION_MAX_MARGIN}

# ---- rates and the inference / dispatch loop -------------------------------------------------
OBS_HZ = 30  # observation and action rate (Hz)
CONTROL_HZ = 500  # FR3 joint impedance controller (Hz)
INFERENCE_EVERY = 4  # observation steps between inference events
INFERENCE_HZ = OBS_HZ / INFERENCE_EVERY  # 7.5 Hz, about 133 ms
NUM_SAMPLES = 10  # M latent samples (action chunks) per inference
CHUNK_SIZE = 100  # k + 1 action steps per chunk (k = 99, about 3.33 s)
ENSEMBLE_WINDOW = 30  # steps of each control candidate kept for temporal ensembling (1 s)
ENSEMBLE_DECAY = 0.25  # m in w_i = exp(-m i), i = 0 the oldest prediction
ENSEMBLE_MAX_PREDICTIONS = 8  # N_buf
DISPATCH_EVERY = 12  # steps per dispatched segment (400 ms, 2.5 Hz)
EPISODE_STEPS = 420  # 30 Hz steps per trial (14 s)

# ---- action-deviation signal and stiffness ---------------------------------------------------
GAMMA = 0.1  # EMA smoothing factor
W_START = 0.1  # offset weight at kappa = 0
W_END = 0.9  # offset weight at kappa = k
DALPHA_MAX = 0.005  # slew limit of alpha per 500 Hz tick
ALPHA0 = 1.0  # initial alpha (stiff)

# ---- data and protocol -----------------------------------------------------------------------
DIRECTIONS = ("right", "forward", "left", "backward")  # the evaluation cycle's order
STIFFNESS_PROFILES = ("low", "high")  # recorded demonstrations (Table I)
TRIALS_PER_CONDITION = 15  # demonstrations per (stiffness, direction): 120 in all
DEMONSTRATIONS = 120
TRAIN_TRIALS = 100
VAL_TRIALS = 20
EVAL_TRIALS_PER_DIRECTION = 15  # 60 per condition, 180 online trials
CAMERA_WIDTH, CAMERA_HEIGHT = 640, 480  # RealSense D435 RGB
IMAGE_SIZE = 224  # model input, resized from the camera image

# ---- model: the CVAE additions (paper) on FACTR's base architecture (adopted) ----------------
LATENT_DIM = 16  # d_z
BETA = 1.0  # KL coefficient
POSTERIOR_LAYERS = 3  # q_phi: Transformer encoder layers
POSTERIOR_HEADS = 8
PRIOR_LAYERS = 3  # p_psi: MLP layers (GELU)
CURRICULUM_START_SCALE = 7.0  # FACTR's latent-space curriculum
ACTION_DIM = 7  # d_a: FR3 joint positions
TORQUE_DIM = 7  # external joint-torque estimates

# ---- training: FACTR's hyper-parameters, which the paper adopts ------------------------------
LR = 3e-4  # AdamW learning rate
WEIGHT_DECAY = 0.05
WARMUP_STEPS = 250  # linear warm-up, then cosine decay
BATCH_SIZE = 128
MAX_STEPS = 20_000
