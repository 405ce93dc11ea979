"""pact: generative action-chunk sampling for adaptive stiffness control in pHRI.

Entry points (each takes Hydra overrides): ``python -m pact.collect | train | calibrate | eval |
report | pipeline | bench``.
"""

__version__ = "0.1.0"
