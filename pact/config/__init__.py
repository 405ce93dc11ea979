"""The typed config of every stage and its registration with Hydra.

``registry`` assembles the sections (``stages``, ``bench``, ``diagnose``, ``mechanism``,
``pipeline`` here; the component configs in ``pact.model.config``, ``pact.control.config``,
``pact.robot.config`` and ``sim.config``) into one schema and validates a composed config;
``cli.entry_point`` turns a stage function into a ``python -m pact.<verb>`` command.
"""
