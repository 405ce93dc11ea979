# The root of pact's config tree. Every stage (python -m pact.<verb>) composes this file.
# One folder per concern; presets size the whole pipeline; +exp=... picks a condition.
defaults:
  - config_schema          # typed schema (pact/config.py): bad overrides fail before a run starts
  - _self_                 # this file's values first, so presets and exps can override them
  - paths: default
  - hydra: default
  - data: default
  - sim: default
  - human: v1
  - controller: adaptive
  - model: cvae
  - trainer: default
  - logger: wandb
  - eval: default
  - preset: small          # smoke | small | paper

seed: 0
# An exported policy directory for calibrate/eval, or a scripted policy (expert, hold, wrong).
policy: null
exp_name: none
# A Lightning checkpoint to resume training from exactly (else the run's own last.ckpt, if any).
ckpt_path: null
# python -m pact.report sweep=<multirun dir>: aggregate an eval sweep (same as report.sweep).
sweep: null

calibrate:
  num_episodes: 10          # paper: 10 validation trials
  min_margin: 0.10          # subtracted from the mean of per-trial minima
  max_margin: 0.40          # subtracted from the mean of per-trial maxima

report:
  sweep: null               # a multirun dir to aggregate instead of the pipeline's outputs
  video: true

pipeline:
  stages: [collect, train_proposed, train_factr, calibrate, eval_proposed, eval_ablation, eval_factr, report]

bench:
  repeats: 20
  warmup: 3
  sizes: [smoke, small, paper]   # model sizes whose inference and training are measured
  sections: null                 # null: all (inference, control, simulation, training, collection)
  paper_repeats: 3               # a paper-size M = 10 sample takes about 1 s on this CPU
  threads: 1                     # torch threads per measured process (2 thrash on 2 shared cores)
  thread_sweep: [1, 2]
  isolate: true                  # one process per job, so each peak RSS is its own
  train_steps: 5
  max_cpu_train_batch: 8         # paper-size training batch on CPU (the preset's is recorded too)
  control_ticks: 2000
  collect_episodes: 1
