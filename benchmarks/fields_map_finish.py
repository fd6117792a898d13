"""CPU of the main job's fields map in the figure process: prepared, warmed up, finished.

    python benchmarks/fields_map_finish.py [ROUNDS]

Runs the main job once (``examples/indentation.toml``, figures off) for its record, then, in
ROUNDS (default 5) fresh interpreters each, prepares and finishes ``fields.png`` as the figure
process does after its warm-up figure (:mod:`pfdem.plots.prepared`) in three ways, alternated:

- ``whole``: the figure drawn whole from the preview and again by the finish (what the
  figure process did before :mod:`pfdem.plots.redraw`);
- ``warm``: drawn without its changing artists, those drawn once (``warm_up``), then
  redrawn alone on the background by the finish (the record comes late);
- ``cold``: the same without the warm-up (the record comes while the figure is prepared).

Prints the CPU time (``time.process_time``) of each part: building the frame and drawing it
into memory (``prepare``), the warm-up, and the finish (fill, draw, PNG encoding, write).
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, sys, tempfile, time
from pathlib import Path
from pfdem.io.run_data import RunFolder, preview_record, read_run_record
from pfdem.plots import indentation, prepared, style
from pfdem.plots.figure_process import _warm_up

mode, run_dir = sys.argv[1], Path(sys.argv[2])
record = read_run_record(RunFolder(run_dir))
preview = preview_record(record.scenario, record.first_snapshot)
_warm_up()
spec = indentation.FIGURES[2]
out = Path(tempfile.mkdtemp())
clock = time.process_time
t0 = clock()
if mode == "whole":
    fields_map = indentation._fields_frame(preview.last_snapshot)
    finish = prepared.finished_once(
        fields_map.fig,
        lambda r: indentation._fields_data(
            fields_map.fig, fields_map.meshes, preview.last_snapshot, r.last_snapshot
        ),
        "fields.png",
        indentation._fields,
    )
else:
    finish = spec.prepare(preview)
t1 = clock()
if mode == "warm":
    finish.warm_up()
t2 = clock()
finish(record, out)
t3 = clock()
print(json.dumps({"prepare": t1 - t0, "warm_up": t2 - t1, "finish": t3 - t2}))
"""


def main(rounds: int) -> None:
    run_dir = Path(tempfile.mkdtemp()) / "run"
    command = [sys.executable, "-m", "pfdem.cli", "run", "examples/indentation.toml"]
    command += ["--out", str(run_dir), "--no-progress", "--set", "output.figures=false"]
    subprocess.run(command, cwd=REPO, check=True, capture_output=True)
    modes = ("whole", "warm", "cold")
    times: dict[str, list[dict[str, float]]] = {mode: [] for mode in modes}
    for k in range(rounds):
        for mode in modes if k % 2 == 0 else modes[::-1]:
            done = subprocess.run(
                [sys.executable, "-c", CHILD, mode, str(run_dir)],
                cwd=REPO,
                check=True,
                capture_output=True,
                text=True,
            )
            times[mode].append(json.loads(done.stdout.strip().splitlines()[-1]))
    print(f"{rounds} fresh interpreters per way, CPU seconds, median (range)")
    for mode in modes:
        parts = []
        for part in ("prepare", "warm_up", "finish"):
            values = [t[part] for t in times[mode]]
            parts.append(
                f"{part} {statistics.median(values):.3f} ({min(values):.3f}-{max(values):.3f})"
            )
        total = [sum(t.values()) for t in times[mode]]
        print(f"{mode:6s} " + " | ".join(parts) + f" | total {statistics.median(total):.3f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
