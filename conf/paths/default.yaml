# Every artefact of every stage lives under output_dir; two runs with different output dirs never
# touch each other. Relative paths are taken from the directory pact was launched in.
# Keys and defaults: pact.config.stages.PathsConfig (output_dir: outputs; data_dir, runs_dir and
# report_dir under it).
