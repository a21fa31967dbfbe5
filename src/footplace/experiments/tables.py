"""Writing a study's rows as markdown, CSV and JSON files side by side."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

__all__ = ["write_table_files"]


def write_table_files(out_dir, stem: str, rows: list[dict], markdown: str) -> list[Path]:
    """Write ``STEM.md`` (``markdown``), ``STEM.csv`` and ``STEM.json`` (``rows``) into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    texts = {
        f"{stem}.md": markdown,
        f"{stem}.csv": buffer.getvalue(),
        f"{stem}.json": json.dumps(rows, indent=2) + "\n",
    }
    paths = []
    for name, text in texts.items():
        (out / name).write_text(text)
        paths.append(out / name)
    return paths
