# Hydra's own outputs (composed config, overrides, logs) go under paths.output_dir too.
run:
  dir: ${paths.output_dir}/hydra/${hydra.job.name}/${now:%Y-%m-%d_%H-%M-%S}
sweep:
  dir: ${paths.output_dir}/multirun/${hydra.job.name}/${now:%Y-%m-%d_%H-%M-%S}
  subdir: ${hydra.job.num}_${hydra.job.override_dirname}
job:
  chdir: false
  config:
    override_dirname:
      exclude_keys: [policy, paths.output_dir]
