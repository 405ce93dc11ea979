"""``python -m pact.eval +exp=proposed|ablation|factr|expert``: closed-loop trials in the harness.

The stage is ``pact.experiment.evaluation.run``; this module only makes it a command.
"""

from pact.config.cli import entry_point
from pact.experiment.evaluation import run

main = entry_point(run, "eval")

if __name__ == "__main__":
    main()
