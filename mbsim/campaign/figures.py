"""A campaign's summary figures: the envelope of its retained series and its metric histograms.

``envelope.png``: one panel per retained component, every successful run's series
faint, with the median and the 5-95 % band over the runs (at each sample time of
the runs that share the most common time grid). ``metrics.png``: a histogram of
each metric over the successful runs, with the failed runs counted in the title.
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import numpy as np

from mbsim.campaign.campaign import OK, Campaign
from mbsim.campaign.folder import CampaignFolder
from mbsim.timeseries import component_names

__all__ = ["write_figures"]


def write_figures(folder: CampaignFolder, campaign: Campaign) -> list[Path]:
    """Write the figures into the folder; returns their paths (none without data)."""
    import matplotlib

    matplotlib.use("Agg")
    summary = folder.summary_columns()
    ok = summary["status"] == OK
    ok_runs = [int(r) for r in summary["run"][ok]]
    failed = len(ok) - len(ok_runs)
    paths = []
    envelope = _envelope(folder, ok_runs, campaign.name, failed)
    if envelope is not None:
        paths.append(envelope)
    if campaign.metrics and ok_runs:
        values = {m: summary[m][ok] for m in campaign.metrics}
        paths.append(_histograms(folder, values, campaign.name, failed))
    return paths


def _grid(n: int) -> tuple[int, int]:
    cols = min(3, n)
    return math.ceil(n / cols), cols


def _envelope(folder: CampaignFolder, runs: list[int], name: str, failed: int) -> Path | None:
    import matplotlib.pyplot as plt

    series = [s for s in (folder.series(i) for i in runs) if s]
    if not series:
        return None
    # The runs on the most common time grid (a run that ended early has fewer samples).
    grids = Counter(s["t"].tobytes() for s in series)
    common = grids.most_common(1)[0][0]
    series = [s for s in series if s["t"].tobytes() == common]
    names = [k for k in series[0] if k != "t"]
    panels = [(k, j, label) for k in names
              for j, label in enumerate(component_names(k, series[0][k].shape[1:]))]
    rows, cols = _grid(len(panels))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False,
                             sharex=True)
    t = series[0]["t"]
    for ax, (key, j, label) in zip(axes.flat, panels):
        values = np.stack([s[key].reshape(len(t), -1)[:, j] for s in series])
        ax.plot(t, values.T, color="C0", alpha=max(0.02, min(0.3, 8.0 / len(values))), lw=0.6)
        lo, mid, hi = np.percentile(values, [5, 50, 95], axis=0)
        ax.fill_between(t, lo, hi, color="C1", alpha=0.3, label="5-95 %")
        ax.plot(t, mid, color="C1", lw=1.2, label="median")
        ax.set_title(label)
        ax.grid(alpha=0.3)
    for k, ax in enumerate(axes.flat):
        if k >= len(panels):
            ax.set_visible(False)
        elif k + cols >= len(panels):  # the lowest panel of its column
            ax.set_xlabel("t [s]")
            ax.tick_params(labelbottom=True)
    axes.flat[0].legend(loc="upper right", fontsize=8)
    fig.suptitle(f"{name}: {len(series)} runs" + (f" ({failed} failed, not shown)"
                                                   if failed else ""))
    fig.tight_layout()
    path = folder.path / "envelope.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _histograms(folder: CampaignFolder, values: dict[str, np.ndarray], name: str,
                failed: int) -> Path:
    import matplotlib.pyplot as plt

    rows, cols = _grid(len(values))
    n = len(next(iter(values.values())))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
    for ax, (metric, column) in zip(axes.flat, values.items()):
        ax.hist(column, bins=min(30, max(5, n // 4)), color="C0")
        ax.set(title=metric, ylabel="runs")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(values):]:
        ax.set_visible(False)
    fig.suptitle(f"{name}: metrics of {n} runs" + (f" ({failed} failed)" if failed else ""))
    fig.tight_layout()
    path = folder.path / "metrics.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
