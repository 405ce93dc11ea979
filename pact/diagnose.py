"""``python -m pact.diagnose policy=<dir>``: how well a trained policy fits its demonstrations.

The stage is ``pact.training.diagnosis.run``; this module only makes it a command.
"""

from pact.config.cli import entry_point
from pact.training.diagnosis import run

main = entry_point(run, "diagnose")

if __name__ == "__main__":
    main()
