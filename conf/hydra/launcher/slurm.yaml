# SLURM through submitit: python -m pact.train -m hydra/launcher=slurm +exp=proposed,factr seed=0,1,2
# Needs the optional extra: pip install -e '.[slurm]'. Each job gets one GPU node slot; Lightning
# picks the GPU (trainer.accelerator=auto) and DDP when trainer.devices > 1.
defaults:
  - submitit_slurm

timeout_min: 720
nodes: 1
tasks_per_node: 1
gpus_per_node: 1
cpus_per_task: 8
mem_gb: 64
partition: null
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
