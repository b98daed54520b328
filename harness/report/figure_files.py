"""The names of a run's figures (here, not in :mod:`harness.report.plots`: a command can name
them without importing matplotlib)."""
from __future__ import annotations

from pathlib import Path

#: The figures of every run, ``STEM_KIND.png``; a tracking scenario also gets ``STEM_path.png``.
KINDS = ("pose", "velocities", "inputs")
TRACKING_KINDS = ("path",)


def figure_files(out_dir: str | Path, stem: str, tracking: bool) -> list[Path]:
    """The PNG files :func:`harness.report.plots.plot_all` writes for a run."""
    kinds = KINDS + (TRACKING_KINDS if tracking else ())
    return [Path(out_dir) / f"{stem}_{kind}.png" for kind in kinds]
