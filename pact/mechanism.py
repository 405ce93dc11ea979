"""``python -m pact.mechanism`` (or ``+exp=mechanism``): does the physics make stiffness matter?

The stage is ``pact.experiment.mechanism.run``; this module only makes it a command.
"""

from pact.config.cli import entry_point
from pact.experiment.mechanism import run

main = entry_point(run, "mechanism")

if __name__ == "__main__":
    main()
