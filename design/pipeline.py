"""The `surfaces` stage: sweep -> fit -> check -> export, for one or both axes.

Writes ``<out>/<axis>_points.csv`` (one row per grid point), ``<out>/<axis>.json`` (our
surfaces) and ``<out>/paper/<axis>.json`` (the paper's), each atomically. Nothing is
written for an axis whose sweep has a failed point (unless ``allow_failures``) or whose
surfaces are not positive over the domain.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

from .atomic import atomic_write_text
from .config import AxisConfig
from .export import surface_document, tool_versions, write_document
from .paper import paper_surfaces
from .surface import Surface, fit_surface
from .sweep import DEFAULT_CACHE, sweep_axes

__all__ = ["PipelineError", "fit_axis", "domain_samples", "check_positive", "write_paper_surfaces",
           "run_surfaces"]

GAINS = ("kp", "ki", "kd")


class PipelineError(RuntimeError):
    """A stage refused to produce an output; the message says which and why."""


def fit_axis(cfg: AxisConfig, table: pd.DataFrame) -> dict[str, Surface | float]:
    """Fit the configured surface model of each gain to the solved points of ``table``."""
    ok = table[table["success"].astype(bool)]
    out: dict[str, Surface | float] = {}
    for gain in GAINS:
        bounds = cfg.gains[gain]
        if bounds.fixed is not None:
            out[gain] = float(bounds.fixed)
        else:
            out[gain] = fit_surface(ok["x2"], ok["x3"], ok[gain], cfg.surfaces[gain])
    return out


def domain_samples(cfg: AxisConfig, density: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """(X2, X3) on a grid ``density`` times denser than the design grid, inside the
    trapezoid domain (X2 half-width interpolated linearly between X3 levels)."""
    order = np.argsort(cfg.grid.x3)
    x3_levels = np.asarray(cfg.grid.x3)[order]
    halfwidth = np.asarray(cfg.grid.x2_halfwidth)[order]
    n3 = (len(x3_levels) - 1) * density + 1
    x3 = np.interp(np.linspace(0, len(x3_levels) - 1, n3), np.arange(len(x3_levels)), x3_levels)
    n2 = (cfg.grid.x2_points - 1) * density + 1
    x2_all, x3_all = [], []
    for c in x3:
        a = np.interp(c, x3_levels, halfwidth)
        x2_all.append(np.linspace(-a, a, n2))
        x3_all.append(np.full(n2, c))
    return np.concatenate(x2_all), np.concatenate(x3_all)


def check_positive(cfg: AxisConfig, surfaces: dict[str, Surface | float], label: str) -> dict[str, float]:
    """Smallest value of each gain over the domain; raises :class:`PipelineError` if one is <= 0
    (a surface that changes sign would schedule a destabilising gain)."""
    x2, x3 = domain_samples(cfg)
    lows = {}
    for gain, s in surfaces.items():
        values = s(x2, x3) if isinstance(s, Surface) else np.full(x2.shape, s)
        k = int(np.argmin(values))
        lows[gain] = float(values[k])
        if not values[k] > 0 and not (gain == "ki" and values[k] == 0 and not isinstance(s, Surface)):
            raise PipelineError(f"{label}: surface {gain} is {values[k]:.4g} <= 0 at X2 = {x2[k]:.4g}, "
                                f"X3 = {x3[k]:.4g}; not exported")
    return lows


PAPER_NOTE = ("The paper's published surfaces (Sim & Jin 2022, eq. 17-20 and 22-24, signs restored), "
              "with its printed normalisation constants. The paper does not state the angle unit of its "
              "gains: the coefficients are exported as printed and read here as rad. X1 of x_empty, the "
              "torque limit and the filter constants are this toolchain's assumptions, not the paper's.")


def write_paper_surfaces(cfg: AxisConfig, out_dir: Path) -> Path:
    path = Path(out_dir) / "paper" / f"{cfg.axis}.json"
    doc = surface_document(cfg, paper_surfaces(cfg.axis), source="paper", note=PAPER_NOTE)
    write_document(path, doc)
    return path


def _provenance(cfg: AxisConfig, table: pd.DataFrame) -> dict:
    ok = table["success"].astype(bool)
    return {
        "config_sha256": cfg.digest(),
        "tools": tool_versions(),
        "points_csv": f"{cfg.axis}_points.csv",
        "solver": {
            "points": int(len(table)),
            "solved": int(ok.sum()),
            "failed": int((~ok).sum()),
            "retried": int((table.loc[ok, "retries"] > 0).sum()),
            "at_bound": int((table.loc[ok, "at_bound"].fillna("") != "").sum()),
            "iterations": int(table.loc[ok, "iterations"].sum()),
        },
    }


def write_points(table: pd.DataFrame, path: Path) -> None:
    atomic_write_text(path, table.to_csv(index=False, float_format="%.10g", lineterminator="\n"))


def run_surfaces(cfgs: list[AxisConfig], out_dir: Path = Path("surfaces"), *, n_jobs: int = -1,
                 backend: str = "loky", cache: Path | None = DEFAULT_CACHE, allow_failures: bool = False,
                 inject_failures: dict | None = None, progress: bool = True) -> dict[str, dict]:
    """Run the whole `surfaces` stage; returns per axis the table, surfaces and output paths."""
    out_dir = Path(out_dir)
    # all axes in one pool of workers; a failed point (without allow_failures) raises here,
    # before anything is written
    tables = sweep_axes(cfgs, n_jobs=n_jobs, backend=backend, cache=cache, allow_failures=allow_failures,
                        inject_failures=inject_failures, progress=progress)
    results = {}
    for cfg in cfgs:
        table = tables[cfg.axis]
        surfaces = fit_axis(cfg, table)
        lows = check_positive(cfg, surfaces, f"{cfg.axis} (design)")
        failed = table.loc[~table["success"].astype(bool), ["level", "x2", "x3"]]
        doc = surface_document(cfg, surfaces, provenance=_provenance(cfg, table),
                               failed_points=[[int(r.level), float(r.x2), float(r.x3)] for r in failed.itertuples()])
        points_path = out_dir / f"{cfg.axis}_points.csv"
        json_path = out_dir / f"{cfg.axis}.json"
        write_points(table, points_path)
        write_document(json_path, doc)
        paper_path = write_paper_surfaces(cfg, out_dir)
        results[cfg.axis] = {"table": table, "surfaces": surfaces, "min_gain": lows,
                             "paths": [points_path, json_path, paper_path]}
        if progress:
            fits = ", ".join(f"{g} R2 {s.r2:.4f}" for g, s in surfaces.items() if isinstance(s, Surface))
            print(f"[{cfg.axis}] {len(table)} points ({table.attrs['solved']} solved now); {fits}; "
                  f"wrote {json_path}", file=sys.stderr)
    if progress:
        seconds = next(iter(tables.values())).attrs["seconds"] if tables else 0.0
        print(f"sweep of {sum(len(t) for t in tables.values())} points in {seconds:.1f} s", file=sys.stderr)
    return results
