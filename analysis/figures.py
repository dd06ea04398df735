"""Figures of the report (matplotlib, no display): per-task success with intervals for every
method, the paper's figure marked on each bar, and the ablations' deltas from full ViTaR,
port beside paper."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from analysis.paper import TASK_ORDER


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")  # files only; no display on a server or in CI
    import matplotlib.pyplot as plt

    return plt


def success_bars(numbers: pd.DataFrame, path: Path) -> Path:
    """Grouped bars: per task (and the mean), one bar per method with its Wilson 95%
    interval; a black tick where the paper reports that method's figure."""
    plt = _pyplot()
    rows = list(dict.fromkeys(numbers["row"]))
    columns = [c for c in (*TASK_ORDER, "mean") if c in set(numbers["column"])]
    width = 0.8 / max(1, len(rows))
    fig, ax = plt.subplots(figsize=(max(8.0, 1.5 * len(columns)), 4.2))
    x = np.arange(len(columns))
    for i, row in enumerate(rows):
        sub = numbers[numbers["row"] == row].set_index("column")
        port = np.array([sub.at[c, "port"] if c in sub.index else np.nan for c in columns],
                        dtype=float)
        lo = np.array([sub.at[c, "ci_low"] if c in sub.index and "ci_low" in sub else np.nan
                       for c in columns], dtype=float)
        hi = np.array([sub.at[c, "ci_high"] if c in sub.index and "ci_high" in sub
                       else np.nan for c in columns], dtype=float)
        err = np.vstack([np.nan_to_num(port - lo), np.nan_to_num(hi - port)])
        pos = x - 0.4 + width * (i + 0.5)
        ax.bar(pos, port, width, yerr=err, capsize=2, label=row, error_kw={"lw": 0.8})
        paper = np.array([sub.at[c, "paper"] if c in sub.index else np.nan for c in columns],
                         dtype=float)
        ax.scatter(pos, paper, marker="_", s=120, color="black", zorder=3,
                   label="paper" if i == 0 else None)
    ax.set_xticks(x, columns, rotation=20)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success rate")
    ax.set_title("Success per task: this port (bars, Wilson 95%) and the paper (black ticks)")
    ax.legend(fontsize=7, ncol=4, loc="upper center", bbox_to_anchor=(0.5, -0.18))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def ablation_deltas(tables: list[tuple[str, pd.DataFrame]], path: Path) -> Path:
    """Horizontal bars: each ablated variant's mean success minus full ViTaR's, in points,
    this port's beside the paper's. `tables` are (family, numbers) of the ablation tables."""
    plt = _pyplot()
    labels, port, paper = [], [], []
    for family, numbers in tables:
        avg = numbers[numbers["column"] == "Avg. (%)"].set_index("row")
        full = [r for r in avg.index if "Full" in r or "downwtd" in r]
        if not full:
            continue
        f = avg.loc[full[0]]
        for row in avg.index:
            if row == full[0]:
                continue
            labels.append(f"{family}: {row}")
            p = avg.at[row, "port"]
            port.append(np.nan if p is None or f["port"] is None else p - f["port"])
            paper.append(avg.at[row, "paper"] - f["paper"])
    fig, ax = plt.subplots(figsize=(8.0, 0.32 * len(labels) + 1.2))
    y = np.arange(len(labels))
    ax.barh(y - 0.2, np.array(port, dtype=float), 0.4, label="this port")
    ax.barh(y + 0.2, np.array(paper, dtype=float), 0.4, label="paper", color="0.6")
    ax.axvline(0, color="black", lw=0.8)
    ax.set_yticks(y, labels, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("mean success minus full ViTaR's (percentage points)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
