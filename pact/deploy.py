"""``python -m pact.deploy robot.host=<ip> policy=<dir>``: one trial of a policy on an FR3.

The stage is ``pact.robot.deployment.run``; this module only makes it a command, with the one
flag that is not a Hydra override: ``--dry-run`` (``robot.dry_run=true``).
"""

import sys

from pact.config.cli import entry_point
from pact.robot.deployment import run


def with_dry_run(argv: list[str]) -> list[str]:
    """``argv`` with ``--dry-run`` replaced by ``robot.dry_run=true``, placed after the last
    override so it wins over any ``robot.dry_run=`` and before any trailing Hydra flag: Hydra's
    parser takes the overrides as one run of positionals, so ``... --cfg job robot.dry_run=true``
    would be refused (unrecognized arguments)."""
    if "--dry-run" not in argv:
        return list(argv)
    rest = [a for a in argv if a != "--dry-run"]
    last = max((i for i, a in enumerate(rest) if i and "=" in a and not a.startswith("-")),
               default=0)
    return [*rest[:last + 1], "robot.dry_run=true", *rest[last + 1:]]


def main() -> None:
    sys.argv = with_dry_run(sys.argv)
    entry_point(run, "deploy")()


if __name__ == "__main__":
    main()
