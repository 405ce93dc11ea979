# The demonstration store: what `python -m pact.collect` records and what training reads.
# Store: ${paths.data_dir}/<name>/ (manifest.json, stats.json, one zip per episode).
# Every key and its default (the paper's numbers) is pact.config.stages.DataConfig; the gains recorded
# for each of data.stiffness_profiles are Table I's, from pact.control.profiles. Presets set
# name and trials_per_condition.
name: default
