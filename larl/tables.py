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


def all_and_successful(all_tracks: float, successful: float, digits: int) -> str:
    """A mean over all tracks / over the successful ones ("–" when none succeeded)."""
    return f"{all_tracks:.{digits}f} / " + ("–" if math.isnan(successful) else f"{successful:.{digits}f}")


def metric_cells(r) -> dict[str, object]:
    """Table II's metrics of one aggregate row (:func:`larl.metrics.summarise_tracks`), formatted."""
    return {"Tracks": r.tracks, "TTC S.": f"{r.ttc_score:.2f}", "S.R. [%] [95% CI]": success_rate_cell(r),
            "S.R. survivable [%] (tracks)": f"{r.sr_survivable:.1f} ({r.survivable_tracks})",
            "Avg. Pro. [m]": f"{r.avg_progress:.1f}", "Max. Pro. [m]": f"{r.max_progress:.1f}",
            "Avg. Vel [m/s] all / succ.": all_and_successful(r.avg_velocity, r.avg_velocity_success, 2),
            "Avg. Jerk [m/s³] all / succ.": all_and_successful(r.avg_jerk, r.avg_jerk_success, 3),
            "Avg. Acc. [m/s²] all / succ.": all_and_successful(r.avg_acceleration, r.avg_acceleration_success, 3),
            "Avg. L.C.": round_mean(r.avg_lane_changes)}
