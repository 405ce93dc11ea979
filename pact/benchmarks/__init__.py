"""The pieces of ``python -m pact.bench``: one module per measured part of the loop.

- ``timing``: repeated timing (median, p90), peak memory, the machine record;
- ``sizes``: the model / trainer sizes each preset defines, random-init policies;
- ``inference``: batched M-sample vs sequential vs deterministic ``Policy.sample``;
- ``control``: one 500 Hz tick (reuses ``pact.control.microbench``);
- ``simulation``: physics ticks per second in contact, real-time factor of whole trials;
- ``training``: seconds per optimiser step and samples per second on synthetic batches;
- ``collection``: expert episodes per minute and bytes per episode;
- ``table``: the goals and the printed table.

Every section function takes plain values (no OmegaConf) and returns a JSON-ready dict, so
``pact.bench`` can run each in a fresh process and read that process's own peak memory.
"""
