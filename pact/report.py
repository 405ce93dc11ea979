"""``python -m pact.report``: report.md, figures and videos of a preset's pipeline outputs.

The stage is ``pact.reporting.stage.run``; this module only makes it a command.
"""

from pact.config.cli import entry_point
from pact.reporting.stage import run

main = entry_point(run, "report")

if __name__ == "__main__":
    main()
