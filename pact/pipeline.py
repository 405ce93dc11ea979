"""``python -m pact.pipeline preset=small``: from nothing to the paper's table and figures.

The stage is ``pact.experiment.pipeline.run``; this module only makes it a command.
"""

from pact.config.cli import entry_point
from pact.experiment.pipeline import run

main = entry_point(run, "pipeline")

if __name__ == "__main__":
    main()
