"""Experiments in the harness, for any agent: the stages behind ``collect``, ``eval``,
``calibrate``, ``mechanism`` and ``pipeline``, and what they share (agents, one trial's glue,
DAgger relabelling, injected faults)."""
