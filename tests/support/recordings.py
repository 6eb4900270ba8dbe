"""Reading recordings back in tests: every component row of a recording, comparable."""

from __future__ import annotations

import json
from pathlib import Path

from rerun import chunk as rerun_chunk


def content(path: Path) -> dict[tuple[str, str], list]:
    """Every component of every entity: its rows as (tick, value), sorted; static ones at None.
    Recording properties (which hold the recording's id and name) are left out."""
    store = rerun_chunk.RrdReader(str(path)).stream().collect()
    out: dict[tuple[str, str], list] = {}
    for ch in store.stream():
        if ch.entity_path.startswith("/__properties"):
            continue
        rb = ch.to_record_batch()
        ticks = rb.column("tick").to_pylist() if "tick" in rb.schema.names else [None] * len(rb)
        for name in rb.schema.names:
            if ":" not in name:  # a timeline or the row id
                continue
            rows = out.setdefault((ch.entity_path, name), [])
            values = rb.column(name).to_pylist()
            rows += [(t, json.dumps(v)) for t, v in zip(ticks, values, strict=True)]
    return {k: sorted(v, key=lambda r: (r[0] is not None, r)) for k, v in out.items()}
