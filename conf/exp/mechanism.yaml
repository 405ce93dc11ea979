# @package _global_
# The mechanism gate (issue 14): scripted followers (correct, late, wrong-then-corrected) at
# fixed low / medium / high and at phase-oracle gains, on the same partner seeds; no learned
# policy. `python -m pact.mechanism` runs it (this exp only names the run); the sizes are
# mechanism.* (pact/config/mechanism.py), e.g. mechanism.trials_per_direction=16.
exp_name: mechanism
