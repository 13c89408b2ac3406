"""Where the pipeline's outputs live: the tree's layout, written once.

``surfaces/`` holds what consumers use (the surface JSON, the points table, the C headers, the
paper's surfaces in the same format), ``reports/`` what reviewers read (the studies' JSON, the
PDFs, the bench). Every stage names its files through :class:`Artefacts`, with other folders
where a test or a user gives them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

__all__ = ["Artefacts", "SURFACES", "REPORTS"]

SURFACES = Path("surfaces")
REPORTS = Path("reports")


@dataclass(frozen=True)
class Artefacts:
    """The outputs under the folders ``surfaces`` and ``reports``."""

    surfaces: Path = SURFACES
    reports: Path = REPORTS

    def __post_init__(self):
        object.__setattr__(self, "surfaces", Path(self.surfaces))
        object.__setattr__(self, "reports", Path(self.reports))

    def surface(self, axis: str, source: str = "design") -> Path:
        """The surface JSON of an axis: ours (``source`` "design") or the paper's."""
        return self.surfaces / f"{axis}.json" if source == "design" else self.surfaces / source / f"{axis}.json"

    def points(self, axis: str) -> Path:
        """The points table: one row per grid point."""
        return self.surfaces / f"{axis}_points.csv"

    def header(self, axis: str) -> Path:
        """The C header of our surfaces."""
        return self.surfaces / f"{axis}.h"

    @property
    def montecarlo(self) -> Path:
        return self.reports / "montecarlo.json"

    @property
    def coupled(self) -> Path:
        return self.reports / "coupled.json"

    @property
    def calibration(self) -> Path:
        return self.reports / "calibration.json"

    @property
    def bench(self) -> Path:
        return self.reports / "bench.json"

    def report(self, axis: str) -> Path:
        """The review PDF of an axis."""
        return self.reports / f"{axis}.pdf"

    @property
    def reproduction(self) -> Path:
        return self.reports / "reproduction.pdf"

    @property
    def overview(self) -> Path:
        """The README's picture."""
        return self.reports / "overview.png"
