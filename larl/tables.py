"""Markdown tables from data frames (no optional dependency: pandas' ``to_markdown`` needs tabulate), and the
paper's metrics of one aggregate row as table cells (the report's Table II layout and each run's summary)."""

from __future__ import annotations

import math

import pandas as pd


def markdown_table(frame: pd.DataFrame) -> list[str]:
    """``frame``'s columns and rows as Markdown table lines (values as ``str`` gives them)."""
    lines = ["| " + " | ".join(str(c) for c in frame.columns) + " |", "|" + "---|" * len(frame.columns)]
    return lines + ["| " + " | ".join(str(v) for v in row) + " |" for row in frame.itertuples(index=False)]


def round_mean(x: float) -> str:
    """The paper's "round (mean)" of a count per track."""
    return f"{int(round(x))} ({x:.2f})"


def success_rate_cell(r) -> str:
    """S.R. [%] with its 95 % interval."""
    return f"{r.success_rate:.1f} [{r.sr_low:.0f}, {r.sr_high:.0f}]"


def all_and_successful(name: str, unit: str, all_tracks: float, successful: float, digits: int) -> dict[str, str]:
    """A mean over all tracks and over the successful ones ("–" when none succeeded), as two cells."""
    return {f"{name}, all [{unit}]": f"{all_tracks:.{digits}f}",
            f"{name}, successful [{unit}]": "–" if math.isnan(successful) else f"{successful:.{digits}f}"}


def metric_cells(r) -> dict[str, object]:
    """Table II's metrics of one aggregate row (:func:`larl.metrics.summarise_tracks`), formatted."""
    return {"Tracks": r.tracks, "TTC S.": f"{r.ttc_score:.2f}", "S.R. [%] [95% CI]": success_rate_cell(r),
            "S.R. survivable [%] (tracks)": f"{r.sr_survivable:.1f} ({r.survivable_tracks})",
            "Avg. Pro. [m]": f"{r.avg_progress:.1f}", "Max. Pro. [m]": f"{r.max_progress:.1f}",
            **all_and_successful("Avg. Vel", "m/s", r.avg_velocity, r.avg_velocity_success, 2),
            **all_and_successful("Avg. Jerk", "m/s³", r.avg_jerk, r.avg_jerk_success, 3),
            **all_and_successful("Avg. Acc.", "m/s²", r.avg_acceleration, r.avg_acceleration_success, 3),
            "Avg. L.C.": round_mean(r.avg_lane_changes)}
