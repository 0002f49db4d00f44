"""Markdown tables from data frames (no optional dependency: pandas' ``to_markdown`` needs tabulate)."""

from __future__ import annotations

import pandas as pd


def markdown_table(frame: pd.DataFrame) -> list[str]:
    """``frame``'s columns and rows as Markdown table lines (values as ``str`` gives them)."""
    lines = ["| " + " | ".join(str(c) for c in frame.columns) + " |", "|" + "---|" * len(frame.columns)]
    return lines + ["| " + " | ".join(str(v) for v in row) + " |" for row in frame.itertuples(index=False)]
