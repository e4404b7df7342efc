"""Figures of runs and steady states.

Uses matplotlib's object API (no pyplot state), so figures can be drawn from
worker threads, with one style and deterministic file metadata.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

STYLE = {
    "font.size": 9.0,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "lines.linewidth": 1.2,
    "svg.hashsalt": "stz-gouge",
}
CASE_COLOURS = {
    "frictionless-unvibrated": "#1f77b4",
    "frictionless-vibrated": "#2ca02c",
    "frictional-unvibrated": "#d62728",
    "frictional-vibrated": "#ff7f0e",
}


def new_figure(width: float = 5.0, height: float = 3.4) -> Figure:
    """A figure in the project style."""
    import matplotlib

    fig = Figure(figsize=(width, height), dpi=120, layout="constrained")
    FigureCanvasAgg(fig)
    for k, v in STYLE.items():
        matplotlib.rcParams[k] = v
    return fig


def save(fig: Figure, path: Path) -> None:
    """Save with metadata that does not change from run to run."""
    path = Path(path)
    meta: dict[str, str | None]
    if path.suffix == ".svg":
        meta = {"Date": None, "Creator": None}
    elif path.suffix == ".pdf":
        meta = {"CreationDate": None, "ModDate": None, "Creator": None, "Producer": None}
    else:
        meta = {"Software": None}
    fig.savefig(path, metadata=meta)


def stress_strain(ax, strain: np.ndarray, stress: np.ndarray, label: str | None = None, **kw) -> None:
    """Shear stress (MPa) against imposed strain."""
    ax.plot(strain, np.asarray(stress) / 1e6, label=label, **kw)
    ax.set_xlabel("imposed shear strain")
    ax.set_ylabel("shear stress (MPa)")


def chi_map(fig: Figure, ax, strain: np.ndarray, y: np.ndarray, chi: np.ndarray, thickness: float) -> None:
    """Compactivity over (y / L, strain), as the paper's Fig. 4."""
    mesh = ax.pcolormesh(
        np.asarray(y) / thickness, strain, chi, shading="nearest", cmap="viridis", rasterized=True
    )
    ax.set_xlabel("y / L")
    ax.set_ylabel("imposed shear strain")
    fig.colorbar(mesh, ax=ax, label="compactivity chi")


def run_figures(
    out_dir: Path,
    series: dict[str, np.ndarray],
    y: np.ndarray,
    chi: np.ndarray,
    thickness: float,
    title: str,
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """The run's stress-strain, compactivity-map and localization figures."""
    paths: list[Path] = []
    strain = series["strain"]
    fig = new_figure()
    ax = fig.add_subplot()
    stress_strain(ax, strain, series["shear_stress"], color="k")
    ax.set_title(title)
    for fmt in formats:
        paths.append(out_dir / f"stress-strain.{fmt}")
        save(fig, paths[-1])
    fig = new_figure(5.0, 4.0)
    ax = fig.add_subplot()
    chi_map(fig, ax, strain, y, chi, thickness)
    ax.set_title(title)
    for fmt in formats:
        paths.append(out_dir / f"compactivity.{fmt}")
        save(fig, paths[-1])
    fig = new_figure()
    ax = fig.add_subplot()
    ax.plot(strain, series["localization_fraction"], color="k")
    ax.set_ylim(0.0, 1.05)
    ax.set_xlabel("imposed shear strain")
    ax.set_ylabel("localization fraction")
    ax.set_title(title)
    for fmt in formats:
        paths.append(out_dir / f"localization.{fmt}")
        save(fig, paths[-1])
    return paths


def steady_figure(
    path: Path,
    rows: Sequence[dict[str, object]],
    title: str = "",
    missing: Sequence[tuple[str, float]] = (),
) -> None:
    """chi_ss and mu_ss against strain rate, one colour per case (Fig. 2);
    ``missing`` (case, rate) pairs without a steady state are marked by a cross
    in the case's colour at the foot of each panel, one row per case."""
    fig = new_figure(5.0, 5.5)
    ax_chi, ax_mu = fig.subplots(2, 1, sharex=True)
    for case, colour in CASE_COLOURS.items():
        pts = [r for r in rows if r["case"] == case]
        if not pts:
            continue
        g = np.array([float(r["strain_rate"]) for r in pts])  # type: ignore[arg-type]
        ax_chi.semilogx(g, [r["chi"] for r in pts], ".", ms=3, color=colour, label=case)
        ax_mu.semilogx(g, [r["mu"] for r in pts], ".", ms=3, color=colour, label=case)
    for i, (case, colour) in enumerate(CASE_COLOURS.items()):
        g = [r for c, r in missing if c == case]
        for ax in (ax_chi, ax_mu) if g else ():
            ax.semilogx(g, [0.03 + 0.04 * i] * len(g), "x", ms=4, color=colour,
                        transform=ax.get_xaxis_transform())
    if missing:
        ax_chi.plot([], [], "x", ms=4, color="k", label="no steady state (one row per case)")
    ax_chi.set_ylabel("steady compactivity chi_ss")
    ax_mu.set_ylabel("steady stress ratio mu_ss")
    ax_mu.set_xlabel("strain rate (1/s)")
    ax_chi.legend(fontsize=7)
    if title:
        ax_chi.set_title(title)
    save(fig, path)
