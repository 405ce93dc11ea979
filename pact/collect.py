"""`python -m pact.collect`: record the scripted expert's demonstrations into an episode store.

The stage is ``pact.experiment.collection.run``; this module only makes it a command.
"""

from pact.config.cli import entry_point
from pact.experiment.collection import run

main = entry_point(run, "collect")

if __name__ == "__main__":
    main()
