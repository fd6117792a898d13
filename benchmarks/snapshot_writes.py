"""CPU of one snapshot write of the main job, netCDF and VTK, optionally against another tree.

    python benchmarks/snapshot_writes.py [--rounds N] [--baseline SRC]

Builds the main job's scenario (``examples/indentation.toml``: 215 x 53 cells, 5 fields) and
writes its snapshot N times (default 40) as the output thread does
(:meth:`pfdem.io.run_folder.RunFolder.write_snapshot`): the netCDF file (``vtk=False``:
``write_netcdf`` beside the target, fsync, rename) and the VTK image data with its
``snapshots.pvd`` rewrite, each timed with ``time.process_time``. With ``--baseline SRC``
(e.g. ``/work/main/src``), the ``pfdem/io/run_folder.py`` and ``vtk_series.py`` of that tree
are loaded beside this one's and written alternately with it (A, B, A, B ...), so that both
see the same load. Also printed: the CPU of ``import netCDF4`` after the run's imports (the
output thread pays it at the first snapshot) and of one ``.pvd`` rewrite with and without its
fsync.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

REPO = Path(__file__).resolve().parents[1]


def _import_cost() -> float:
    """ms of CPU of ``import netCDF4`` once the run's own modules are imported."""
    import pfdem.driver.runner
    import pfdem.driver.simulation  # noqa: F401

    if "netCDF4" in sys.modules:
        return float("nan")
    start = time.process_time()
    import netCDF4  # noqa: F401

    return 1e3 * (time.process_time() - start)


def _load(path: Path, name: str, swap: dict[str, ModuleType]) -> ModuleType:
    """``path`` as module ``name``, with ``swap`` standing in for those modules while it runs."""
    saved = {key: sys.modules.get(key) for key in swap}
    sys.modules.update(swap)
    try:
        spec = importlib.util.spec_from_file_location(name, path)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module  # dataclasses look their module up while it runs
        spec.loader.exec_module(module)
    finally:
        for key, value in saved.items():
            if value is None:
                sys.modules.pop(key, None)
            else:
                sys.modules[key] = value
    return module


def _baseline(src: Path) -> ModuleType:
    """The baseline tree's run_folder, its VTK writes through its own vtk_series."""
    vtk = _load(src / "pfdem/io/vtk_series.py", "baseline_vtk_series", {})
    return _load(src / "pfdem/io/run_folder.py", "baseline_run_folder",
                 {"pfdem.io.vtk_series": vtk})  # fmt: skip


def _snapshot() -> tuple[Any, ...]:
    """(time, coords, fields, attrs) of the main job's initial state, copied as the run does."""
    from pfdem.config import load_config
    from pfdem.driver.runner import build_scenario
    from pfdem.io.run_folder import FieldSpec

    scenario = build_scenario(load_config(REPO / "examples/indentation.toml"))
    coords, fields = scenario.snapshot()
    copied = {
        name: FieldSpec(spec.values.copy(), spec.dims, spec.units, spec.long_name)
        for name, spec in fields.items()
    }
    coords = {name: values.copy() for name, values in coords.items()}
    return scenario.time_s, coords, copied, dict(scenario.snapshot_attrs())


def _cpu_ms(call: Callable[[], object]) -> float:
    start = time.process_time()
    call()
    return 1e3 * (time.process_time() - start)


def _write_both(folder: Any, index: int, snapshot: tuple[Any, ...]) -> tuple[float, float]:
    """ms of CPU of snapshot ``index``'s netCDF file, then of its VTK file and index."""
    time_s, coords, fields, attrs = snapshot
    nc = _cpu_ms(lambda: folder.write_snapshot(index, time_s, coords, fields, attrs, vtk=False))
    vtk = _cpu_ms(lambda: folder._write_vtk(index, time_s, coords, fields, None))
    return nc, vtk


def _pvd_costs(folder: Path, rounds: int) -> tuple[float, float, float, float]:
    """(CPU ms, wall ms) of a snapshots.pvd rewrite of 11 entries, with and without fsync."""
    from pfdem.io.vtk_series import pvd_text, update_pvd

    entries = [(2.6e4 * k, f"snapshot_{k:04d}.vti") for k in range(10)]
    (folder / "snapshots.pvd").write_text(pvd_text(entries))
    timings: dict[bool, list[tuple[float, float]]] = {True: [], False: []}
    for _ in range(rounds):
        for synced in (True, False):
            target = folder / ("snapshots.pvd" if synced else "plain.pvd")
            if not synced:
                target.write_text(pvd_text(entries))
            wall, cpu = time.perf_counter(), time.process_time()
            if synced:
                update_pvd(folder, "snapshots", 2.6e5, "snapshot_0010.vti")
            else:  # the same rewrite, renamed onto its target without the fsync
                tmp = folder / ".plain.pvd.tmp"
                tmp.write_text(pvd_text([*entries, (2.6e5, "snapshot_0010.vti")]))
                os.replace(tmp, target)
            cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
            timings[synced].append((1e3 * cpu, 1e3 * wall))
    return tuple(  # type: ignore[return-value]
        statistics.median(t[k] for t in timings[synced]) for synced in (True, False) for k in (0, 1)
    )


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=40)
    parser.add_argument("--baseline", type=Path, default=None)
    args = parser.parse_args(argv)
    import_ms = _import_cost()
    from pfdem.io import run_folder

    snapshot = _snapshot()
    writers = {"this tree": run_folder}
    if args.baseline is not None:
        writers = {"baseline": _baseline(args.baseline), **writers}
    cpu: dict[tuple[str, str], list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        folders = {}
        for name, module in writers.items():
            folders[name] = module.RunFolder(Path(tmp) / name.replace(" ", "_"))
            folders[name].create()
        for k in range(args.rounds + 1):  # the first round warms up, not counted
            for name, folder in folders.items():
                nc, vtk = _write_both(folder, k, snapshot)
                if k:
                    cpu.setdefault((name, "netCDF"), []).append(nc)
                    cpu.setdefault((name, "VTK"), []).append(vtk)
        pvd = _pvd_costs(Path(tmp), args.rounds)
    print(f"load average {os.getloadavg()[0]:.2f}; {args.rounds} rounds, medians, CPU per write")
    print(f"import netCDF4 after the run's imports: {import_ms:.1f} ms CPU")
    for kind in ("netCDF", "VTK"):
        line = [f"{kind:6s}"]
        for name in writers:
            line.append(f"{name}: {statistics.median(cpu[name, kind]):.2f} ms")
        if len(writers) == 2:
            base, this = (statistics.median(cpu[name, kind]) for name in writers)
            line.append(f"ratio baseline / this tree: {base / this:.2f}")
        print("  ".join(line))
    print(f"snapshots.pvd rewrite: {pvd[0]:.2f} ms CPU, {pvd[1]:.2f} ms wall with its fsync; "
          f"{pvd[2]:.2f} ms CPU, {pvd[3]:.2f} ms wall without")  # fmt: skip


if __name__ == "__main__":
    main(sys.argv[1:])
