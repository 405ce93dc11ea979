# SLURM through submitit (issue 46): every job of a Hydra multirun becomes one task of a SLURM job
# array, and the multirun waits for the array, so a sweep's report runs after it as before.
#
#   python -m pact.eval -m hydra/launcher=slurm +exp=proposed,ablation hydra.launcher.partition=cpu
#   LAUNCHER=slurm jobs/claim.sh                      # every sweep built on jobs/sweep_lib.sh
#
# Needs the optional extra (in the lock): pip install -e '.[slurm]'. The sizes below fit one
# evaluation job (eval.num_workers=2 trial processes, one thread each); each is a key to override
# (hydra.launcher.<key>=...). A training job on a GPU node: hydra.launcher.gpus_per_node=1
# hydra.launcher.cpus_per_task=8 hydra.launcher.mem_gb=32 hydra.launcher.timeout_min=720.
# docs/cluster.md says how to size the array from the measured time per trial and per training.
defaults:
  - submitit_slurm

partition: null          # the cluster's default partition
timeout_min: 120         # per job: a 60-trial eval at the small preset takes about 5 min on 2 cores
cpus_per_task: 2         # the eval's two trial workers
mem_gb: 4
gpus_per_node: null      # none for trials
nodes: 1
tasks_per_node: 1
array_parallelism: 256   # jobs of the array running at once
max_num_timeout: 3       # a job pre-empted or timed out is re-queued this often; it resumes (the
                         # trials done under the same config hash are skipped)
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
