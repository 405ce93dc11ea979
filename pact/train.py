"""``python -m pact.train +exp=proposed|factr|ensemble``: train a policy and export it.

The stage is ``pact.training.runner.run``; this module only makes it a command.
"""

from pact.config.cli import entry_point
from pact.training.runner import run

main = entry_point(run, "train")

if __name__ == "__main__":
    main()
