"""``python -m pact.deploy robot.host=<ip> policy=<dir>``: one trial of a policy on an FR3.

The stage is ``pact.robot.deployment.run``; this module only makes it a command, with the one
flag that is not a Hydra override: ``--dry-run`` (``robot.dry_run=true``).
"""

import sys

from pact.config.cli import entry_point
from pact.robot.deployment import run


def main() -> None:
    if "--dry-run" in sys.argv:
        sys.argv = [a for a in sys.argv if a != "--dry-run"] + ["robot.dry_run=true"]
    entry_point(run, "deploy")()


if __name__ == "__main__":
    main()
