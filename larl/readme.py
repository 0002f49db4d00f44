"""The README quotes generated text between ``<!-- NAME:start -->`` and ``<!-- NAME:end -->``."""

from __future__ import annotations

from pathlib import Path


def splice(readme: Path | None, name: str, body: str) -> bool:
    """Replace the content of ``readme``'s ``name`` block by ``body``; False when it has no such block."""
    if readme is None or not readme.is_file():
        return False
    text = readme.read_text()
    start, end = f"<!-- {name}:start -->", f"<!-- {name}:end -->"
    if start not in text or end not in text:
        return False
    head, rest = text.split(start, 1)
    readme.write_text(f"{head}{start}\n{body.strip()}\n{end}{rest.split(end, 1)[1]}")
    return True
