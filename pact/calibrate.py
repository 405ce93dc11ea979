"""``python -m pact.calibrate policy=<dir>``: sigma_min / sigma_max from validation trials.

The stage is ``pact.experiment.calibration.run``; this module only makes it a command.
"""

from pact.config.cli import entry_point
from pact.experiment.calibration import run

main = entry_point(run, "calibrate")

if __name__ == "__main__":
    main()
