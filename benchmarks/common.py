"""What every benchmark records next to its figures: device, commit, date, command."""

from __future__ import annotations

import datetime
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).parent / "results"


def provenance(device: str) -> dict:
    """Pass the commit as WARP_PBR_COMMIT on the GPU machine (its copy of the tree has no current git)."""
    import os

    import warp as wp

    # The variable wins: the GPU machine's copy of the tree may carry a stale .git.
    commit = os.environ.get("WARP_PBR_COMMIT", "")
    if not commit:
        try:
            commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                    cwd=Path(__file__).parent).stdout.strip() or "unknown"
        except OSError:
            commit = "unknown"
    d = wp.get_device(device)
    return {
        "device": device, "device_name": d.name, "commit": commit,
        "date": datetime.date.today().isoformat(), "command": " ".join(["python -m", _main_module(), *sys.argv[1:]]),
        "warp": wp.__version__,
    }


def _main_module() -> str:
    spec = getattr(sys.modules["__main__"], "__spec__", None)
    return spec.name if spec else sys.argv[0]


def median_time(fn, reps: int) -> tuple[float, list[float]]:
    times = [fn() for _ in range(reps)]
    return float(np.median(times)), times


def save(name: str, record: dict) -> Path:
    RESULTS.mkdir(exist_ok=True)
    path = RESULTS / f"{name}.json"
    path.write_text(json.dumps(record, indent=2, default=float))
    return path
