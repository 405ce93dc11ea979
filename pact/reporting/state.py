"""What ``build_report`` collects on its way, shared by the builder and the sections it renders."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class ReportState:
    """What build_report collects on its way, for report.md and report.json."""

    out_dir: Path
    missing: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    figures: dict[str, Path] = field(default_factory=dict)
    videos: dict[str, Path] = field(default_factory=dict)

    def rel(self, path: Path) -> str:
        return str(Path(path).relative_to(self.out_dir))
