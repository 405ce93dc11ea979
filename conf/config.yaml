# The root of pact's config tree. Every stage (python -m pact.<verb>) composes this file.
# One folder per concern; presets size the whole pipeline, recipes choose how it trains;
# +exp=... picks a condition.
#
# The typed schema (pact/config/registry.py, registered as config_schema) holds every key and its default:
# the root keys (seed, policy, exp_name, ckpt_path, sweep) and the sections calibrate, report,
# pipeline and bench have no group file; see pact/config/stages.py, pact/model/config.py and
# pact/control/config.py for what each field means. A bad key or type fails while composing.
defaults:
  - config_schema          # typed schema (pact/config/registry.py): bad overrides fail before a run starts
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
  - harness: v4           # v4 | v3 | v2 | v1: partner model, sensing, scoring (harness/v4 picks sim=v4, human=v3)
  - recipe: paper          # paper | measured: training choices (before preset, which selects its own)
  - preset: small          # smoke | small | paper: sizes only
