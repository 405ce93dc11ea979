# The demonstration store: what `python -m pact.collect` records and what training reads.
# Store: ${paths.data_dir}/<name>/ (manifest.json, stats.json, one zip per episode).
# Presets set name and trials_per_condition; every other number is the paper's.

name: default                 # store directory name; presets use smoke / small / paper

# ---- collection (these keys, with sim, human and seed, form the store's config hash) ----
trial_fn: sim.rollout.run_trial   # dotted path of the trial function (tests inject a fake)
controller: expert                # the scripted expert records the demonstrations
directions: [right, forward, left, backward]
stiffness_profiles: [low, high]
# Paper Table I gains (K in N m/rad, D in N m s/rad), J1..J7, used while recording.
profiles:
  low:
    K: [70, 70, 230, 90, 30, 20, 10]
    D: [7, 7, 12, 6, 2, 1, 1]
  high:
    K: [300, 300, 450, 310, 200, 110, 100]
    D: [40, 40, 50, 30, 20, 10, 10]
trials_per_condition: 15          # paper: 15 -> 120 trials (100 train / 20 val)
val_fraction: 0.16666666666666666 # 20 of 120; see pact/data/split.py for the stratification
# Images are stored already resized to a square of this size (the paper resizes 640x480 to
# 224x224); null keeps the camera resolution. The default, model.image_size, gives training the
# exact pixels the policy sees at inference and keeps small presets' files small.
store_image_size: ${oc.select:model.image_size,224}
image_codec: png                  # png (lossless) | jpeg (about 3x smaller, lossy)
jpeg_quality: 95
png_compression: 3                # 0..9, only speed/size: decoded pixels are the same

# ---- how collection runs (not part of the hash) ----
max_reseeds: 5                    # extra attempts with new seeds when the expert fails a trial
num_workers: 1                    # parallel trial processes; results identical to serial
repair: false                     # true: move damaged/unknown episode files aside and re-collect
progress: true                    # rich progress bar

# ---- loading (pact/data/datamodule.py) ----
cache_in_ram: false               # decode every frame once at start (small stores, fast CPU training)
verify_checksums: true            # sha256 of every episode against the manifest when a split opens
augment:                          # training split only; FACTR-style mild crop + blur
  enabled: true
  crop_scale: [0.9, 1.0]          # area fraction of the random resized crop
  crop_ratio: [0.95, 1.05]        # aspect ratio range of the crop
  blur_prob: 0.5
  blur_sigma: [0.1, 1.0]          # Gaussian blur sigma range (pixels at model resolution)
