# submitit's local executor (issue 46): the same jobs as hydra/launcher=slurm, each in its own
# process on this machine, with submitit's folders and logs: a rehearsal of a cluster sweep
# without SLURM. Needs the optional extra: pip install -e '.[slurm]'.
defaults:
  - submitit_local

timeout_min: 120
cpus_per_task: 2
nodes: 1
tasks_per_node: 1
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
