"""``python -m pact.bench [preset=...]``: what each part of the loop costs, against its budget.

The stage is ``pact.benchmarks.suite.run``; this module only makes it a command.
"""

from pact.benchmarks.suite import run
from pact.config.cli import entry_point

main = entry_point(run, "bench")

if __name__ == "__main__":
    main()
