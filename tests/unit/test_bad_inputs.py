"""Every bad input is a clear error before compute: exit 2, a message naming the key (or the
file and line), the value and what is allowed, never a traceback.

One table of hand-written cases (config files, --set, run folders, preflight checks, campaign
files, calibration CSVs and options) plus, for every key of every config section, a string
where a number is expected and a value beyond each declared bound. The CLI runs in-process
(``pfdem.cli.main``) for speed; a few cases also run as real subprocesses.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import tomllib
import types
import typing
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import tomli_w

from pfdem.cli import main
from pfdem.config import COMMON_SECTIONS
from pfdem.config.registry import scenario_names, scenario_section

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
GOOD_CSV = "pressure_pa,rate_m_per_s\n1e8,1e-11\n2e8,2e-11\n3e8,3e-11\n"
CAMPAIGN_HEAD = (
    '[campaign]\nname = "c"\nbase = "{base}"\nquantity = "front_speed_m_per_s"\n'.replace(
        "{base}", str(EXAMPLES / "planar_front.toml")
    )
)


@dataclass(frozen=True)
class Case:
    """``make(tmp) -> argv`` and the substrings stderr must contain."""

    name: str
    make: Callable[[Path], list[str]]
    expect: tuple[str, ...]


def _file(tmp: Path, name: str, content: str | bytes) -> Path:
    path = tmp / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return path


def config_text(text: str | bytes, *expect: str, name: str) -> Case:
    """``pfdem run FILE`` with the file's content."""
    return Case(
        name,
        lambda tmp: ["run", str(_file(tmp, "c.toml", text)), "--out", str(tmp / "out")],
        expect,
    )


def example_with(example: str, changes: dict[str, Any], *expect: str, name: str) -> Case:
    """``pfdem run FILE`` with an example's config changed (``{"section.key": value}``;
    value ``...`` deletes the key)."""

    def make(tmp: Path) -> list[str]:
        data = tomllib.loads((EXAMPLES / f"{example}.toml").read_text())
        for key, value in changes.items():
            section, field = key.split(".", 1)
            if value is ...:
                data.get(section, {}).pop(field, None)
            else:
                data.setdefault(section, {})[field] = value
        path = tmp / "c.toml"
        path.write_text(tomli_w.dumps(data))
        return ["run", str(path), "--out", str(tmp / "out")]

    return Case(name, make, expect)


def sets(example: str, overrides: list[str], *expect: str, name: str) -> Case:
    """``pfdem run examples/EXAMPLE.toml --set ...``."""

    def make(tmp: Path) -> list[str]:
        argv = ["run", str(EXAMPLES / f"{example}.toml"), "--out", str(tmp / "out")]
        for o in overrides:
            argv += ["--set", o]
        return argv

    return Case(name, make, expect)


def campaign(text: str | bytes, *expect: str, name: str) -> Case:
    """``pfdem sweep FILE --dry-run``."""
    return Case(
        name, lambda tmp: ["sweep", str(_file(tmp, "camp.toml", text)), "--dry-run"], expect
    )


def csv(text: str | bytes, *expect: str, name: str, options: tuple[str, ...] = ()) -> Case:
    """``pfdem calibrate FILE --out ...``."""
    return Case(
        name,
        lambda tmp: [
            "calibrate",
            str(_file(tmp, "d.csv", text)),
            "--out",
            str(tmp / "cal"),
            *options,
        ],
        expect,
    )


def options(*opts: str, expect: tuple[str, ...], name: str) -> Case:
    return csv(GOOD_CSV, *expect, name=name, options=opts)


HAND_WRITTEN: list[Case] = [
    # -- config files -----------------------------------------------------------------------
    config_text(b"\xff\xfe\x00[run]", "c.toml", "not UTF-8", "TOML text", name="binary"),
    config_text("[run]\nscenario = 'planar_front'\x00\n", "c.toml", "binary", name="nul-bytes"),
    config_text("[run]\nend_time_s = = 2\n", "c.toml", "not valid TOML", "line 2", name="syntax"),
    config_text("", "missing required key run.scenario", name="empty-file"),
    config_text("run = 5\n", "run = 5", "must be a table [run]", name="section-not-table"),
    config_text(
        "[run]\nscenario = 'planar_front'\nend_time_s = 1.0\n[physics]\n",
        "[physics]",
        "valid sections",
        name="unknown-section",
    ),
    config_text(
        "[run]\nscenario = 'planar_front'\nend_time_s = 1.0\nfoo = 1\n",
        "run.foo",
        "valid keys of [run]",
        name="unknown-key",
    ),
    config_text("[run]\nend_time_s = 1.0\n", "missing required key run.scenario", name="no-scen"),
    config_text(
        "[run]\nscenario = 'nope'\nend_time_s = 1.0\n",
        "run.scenario = 'nope'",
        "valid: " + ", ".join(scenario_names()),
        name="unknown-scenario",
    ),
    config_text(
        "[run]\nscenario = 5\nend_time_s = 1.0\n", "run.scenario = '5'", "valid:", name="scen-int"
    ),
    config_text(
        "[run]\nscenario = 'planar_front'\n", "missing required key run.end_time_s", name="no-end"
    ),
    example_with(
        "planar_front",
        {"run.end_time_s": "1e5"},
        "run.end_time_s = '1e5'",
        "expected a number, not a string",
        "allowed > 0",
        name="end-time-string",
    ),
    example_with(
        "planar_front",
        {"run.end_time_s": True},
        "run.end_time_s = True",
        "expected a number",
        name="end-time-bool",
    ),
    example_with(
        "planar_front",
        {"run.end_time_s": [1.0]},
        "run.end_time_s = [1.0]",
        "expected a number",
        name="end-time-list",
    ),
    example_with(
        "planar_front",
        {"run.end_time_s": {"a": 1}},
        "run.end_time_s = {'a': 1}",
        "expected a number",
        name="end-time-table",
    ),
    config_text(
        "[run]\nscenario = 'planar_front'\nend_time_s = nan\n",
        "run.end_time_s = nan",
        "finite",
        "allowed > 0",
        name="end-time-nan",
    ),
    config_text(
        "[run]\nscenario = 'planar_front'\nend_time_s = inf\n",
        "run.end_time_s = inf",
        "finite",
        name="end-time-inf",
    ),
    example_with(
        "planar_front", {"run.seed": 2**62 * 4}, "run.seed", "64-bit", ">= 0", name="seed-huge"
    ),
    example_with(
        "planar_front", {"run.seed": 1.5}, "run.seed = 1.5", "expected an integer", name="seed-1.5"
    ),
    example_with(
        "planar_front",
        {"run.max_steps": 1e30},
        "run.max_steps = 10000000000000000",
        "64-bit",
        name="max-steps-1e30",
    ),
    example_with(
        "planar_front",
        {"output.vtk": "yes"},
        "output.vtk = 'yes'",
        "true or false",
        name="vtk-string",
    ),
    example_with(
        "planar_front", {"output.vtk": 1}, "output.vtk = 1", "true or false", name="vtk-int"
    ),
    example_with(
        "planar_front",
        {"numerics.diffusion_solver": 5},
        "numerics.diffusion_solver = 5",
        "expected a string",
        "'lu', 'amg'",
        name="solver-int",
    ),
    example_with(
        "planar_front",
        {"numerics.dt_max_s": "1"},
        "numerics.dt_max_s = '1'",
        "not a string",
        name="dt-max-string",
    ),
    # -- --set ------------------------------------------------------------------------------
    sets("planar_front", ["noequals"], "'noequals'", "section.key=value", name="set-no-equals"),
    sets("planar_front", ["run=5"], "'run=5'", "section.key=value", name="set-no-dot"),
    sets("planar_front", [".x=1"], "'.x=1'", "section.key=value", name="set-no-section"),
    sets("planar_front", ["run.=1"], "'run.=1'", "section.key=value", name="set-no-key"),
    sets("planar_front", ["physics.x=1"], "[physics]", "valid sections", name="set-section"),
    sets("planar_front", ["run.nokey=1"], "run.nokey", "valid keys of [run]", name="set-key"),
    sets(
        "planar_front",
        ["run.end_time_s=abc"],
        "run.end_time_s = 'abc'",
        "expected a number",
        "allowed > 0",
        name="set-text-for-number",
    ),
    sets(
        "planar_front",
        ["run.end_time_s="],
        "run.end_time_s = ''",
        "expected a number",
        name="set-empty",
    ),
    sets(
        "planar_front",
        ['run.end_time_s="1e5"'],
        "run.end_time_s = '1e5'",
        "not a string",
        name="set-quoted-number",
    ),
    sets(
        "planar_front",
        ["run.end_time_s=-5"],
        "run.end_time_s = -5.0",
        "allowed > 0",
        name="set-negative",
    ),
    sets("planar_front", ["run.seed=1e40"], "run.seed", "64-bit", name="set-seed-1e40"),
    sets("planar_front", ["output.vtk=maybe"], "output.vtk = 'maybe'", "true or false", name="b"),
    sets(
        "planar_front",
        ["numerics.diffusion_theta=0.2"],
        "numerics.diffusion_theta = 0.2",
        ">= 0.5 and <= 1",
        name="set-theta",
    ),
    sets("planar_front", ["run.scenario=nope"], "run.scenario = 'nope'", "valid:", name="set-sc"),
    sets(
        "planar_front",
        ["planar_front.width_cells=2.5"],
        "planar_front.width_cells = 2.5",
        "expected an integer",
        ">= 1",
        name="set-int",
    ),
    sets(
        "planar_front",
        ["numerics.diffusion_solver=cholesky"],
        "numerics.diffusion_solver = 'cholesky'",
        "one of 'lu', 'amg'",
        name="set-choice",
    ),
    # -- command line and folders ------------------------------------------------------------
    Case("run-no-config", lambda tmp: ["run"], ("needs a CONFIG.toml",)),
    Case(
        "config-missing",
        lambda tmp: ["run", str(tmp / "nope.toml")],
        ("nope.toml", "does not exist"),
    ),
    Case(
        "config-is-folder",
        lambda tmp: ["run", str(tmp)],
        ("is a folder", "not a TOML file"),
    ),
    Case(
        "resume-with-config",
        lambda tmp: ["run", str(EXAMPLES / "planar_front.toml"), "--resume", str(tmp)],
        ("--resume DIR takes the run folder only",),
    ),
    Case(
        "resume-missing-folder",
        lambda tmp: ["run", "--resume", str(tmp / "gone")],
        ("gone", "does not exist", "nothing to resume"),
    ),
    Case(
        "resume-not-a-run",
        lambda tmp: ["run", "--resume", str(tmp)],
        ("no config.toml", "not a run folder"),
    ),
    Case(
        "out-is-a-file",
        lambda tmp: [
            "run",
            str(EXAMPLES / "planar_front.toml"),
            "--out",
            str(_file(tmp, "f.txt", "x")),
        ],
        ("f.txt", "is not a folder"),
    ),
    Case(
        "out-below-a-file",
        lambda tmp: [
            "run",
            str(EXAMPLES / "planar_front.toml"),
            "--out",
            str(_file(tmp, "f.txt", "x") / "run"),
        ],
        ("f.txt", "Not a directory"),
    ),
    Case(
        "verify-case",
        lambda tmp: ["verify", "--case", "bogus"],
        ("unknown verification case(s) bogus", "valid: tanh_profile"),
    ),
    Case("plot-missing", lambda tmp: ["plot", str(tmp / "gone")], ("gone", "is not a folder")),
    Case(
        "plot-no-series",
        lambda tmp: ["plot", str(_file(tmp, "meta.json", '{"scenario": "planar_front"}').parent)],
        ("series.csv",),
    ),
    # -- cross-field checks and preflight -----------------------------------------------------
    sets(
        "planar_front",
        ["planar_front.length_cells=16"],
        "2 interface widths",
        "12 cells",
        name="front-near-end",
    ),
    sets(
        "indentation",
        ["indentation.film_width_m=1e-6"],
        "indentation.film_width_m = 1e-06",
        "phase_field.interface_width_cells",
        name="film-too-thin",
    ),
    sets(
        "indentation",
        ["indentation.tube_width_m=2e-4"],
        "indentation.tube_width_m = 0.0002",
        "< the indenter radius",
        name="tube-too-wide",
    ),
    sets(
        "indentation",
        ["indentation.rate_windows=1000"],
        "series rows",
        ">= 2002",
        name="rate-windows",
    ),
    sets(
        "indentation",
        ["indentation.pressure_pa=1e10"],
        "indentation.pressure_pa = 10000000000.0",
        "allowed a_s <= 1000",
        "is the pressure in Pa?",
        name="a_s-bound",
    ),
    sets(
        "indentation",
        ["indentation.pressure_pa=1e15"],
        "indentation.pressure_pa",
        "overflows (inf)",
        name="a_s-overflow",
    ),
    sets(
        "indentation",
        ["indentation.pressure_pa=1e-300"],
        "indentation.pressure_pa = 1e-300",
        "a_s - 1",
        "allowed >= 1e-06",
        name="a_s-equals-one",
    ),
    sets(
        "indentation",
        ["chemistry.temperature_k=1e300"],
        "temperature_k = 1e+300",
        "a_s - 1",
        "allowed >= 1e-06",
        name="temperature-huge",
    ),
    sets(
        "indentation",
        ["phase_field.mobility_per_s=1e-300"],
        "phase_field.mobility_per_s = 1e-300",
        "allowed <= 1e+12",
        "singular",
        name="mobility-tiny",
    ),
    sets(
        "indentation",
        ["indentation.pore_diffusivity_factor=1e300"],
        "largest solute diffusivity",
        "allowed <= 1e+12",
        name="pore-factor-huge",
    ),
    sets(
        "planar_front",
        ["planar_front.cell_size_m=1e300"],
        "planar_front.cell_size_m",
        "cannot be set up numerically",
        "OverflowError",
        name="cell-size-huge",
    ),
    sets(
        "planar_front",
        ["planar_front.solute_diffusivity_m2_per_s=1e300"],
        "cannot be set up numerically",
        "diffusivity must be finite",
        name="diffusivity-huge",
    ),
    sets(
        "grain_on_plate",
        ["grain_on_plate.coupling_interval_s=1e9"],
        "grain_on_plate.coupling_interval_s = 1000000000.0",
        "longer than the run",
        "<= run.end_time_s",
        name="coupling-interval",
    ),
    sets(
        "grain_on_plate",
        ["grain_on_plate.margin_m=1e-6"],
        "grain_on_plate.margin_m = 1e-06",
        "2 interface widths",
        name="grain-margin",
    ),
    sets(
        "planar_front",
        ["numerics.dt_max_s=1e-3"],
        "needs at least",
        "numerics.dt_max_s = 0.001",
        "run.max_steps = 10000000",
        name="dt-cap-steps",
    ),
    sets(
        "planar_front",
        ["run.max_steps=3"],
        "needs at least",
        "run.max_steps = 3",
        "explicit stability limit",
        name="max-steps",
    ),
    # -- campaign files -------------------------------------------------------------------------
    campaign(b"\xff\xfe\x00garbage", "camp.toml", "not UTF-8", name="camp-binary"),
    campaign("campaign = 5\n", "campaign = 5", "must be a table", name="camp-not-table"),
    campaign("axes = [1, 2]\n", "axes = [1, 2]", "must be a table", name="camp-axes-array"),
    campaign("[campaign\n", "camp.toml", "not valid TOML", "line 1", name="camp-syntax"),
    campaign("[foo]\n", "[foo]", "valid: axes, campaign", name="camp-unknown-table"),
    campaign(
        CAMPAIGN_HEAD + "foo = 1\n", "campaign.foo", "valid: base, mode", name="camp-unknown-key"
    ),
    campaign('[campaign]\nname = "c"\n', "missing required key campaign.base", name="camp-base"),
    campaign(
        CAMPAIGN_HEAD + 'mode = "random"\n[axes]\n"run.seed" = [1, 2]\n',
        "campaign.mode = 'random'",
        "valid: one_at_a_time, grid",
        name="camp-mode",
    ),
    campaign(
        CAMPAIGN_HEAD.replace('name = "c"', 'name = "a/b"'),
        "campaign.name 'a/b'",
        "letters, digits",
        name="camp-name",
    ),
    campaign(
        CAMPAIGN_HEAD.replace(str(EXAMPLES / "planar_front.toml"), "nope.toml"),
        "campaign.base",
        "nope.toml does not exist",
        name="camp-base-missing",
    ),
    campaign(
        CAMPAIGN_HEAD + '[axes]\n"planar_front.tilt" = 5\n',
        "axes.'planar_front.tilt'",
        "non-empty list",
        name="camp-axis-scalar",
    ),
    campaign(
        CAMPAIGN_HEAD + '[axes]\n"planar_front.tilt" = [0.1, 0.1]\n',
        "axes.'planar_front.tilt'",
        "lists a value twice",
        name="camp-axis-twice",
    ),
    campaign(
        CAMPAIGN_HEAD + '[axes]\n"planar_front.nokey" = [0.1, 0.2]\n',
        "'planar_front.nokey'",
        "not a key of the resolved base config",
        name="camp-axis-unknown",
    ),
    campaign(
        CAMPAIGN_HEAD + 'overrides = "planar_front.tilt=0.2"\n[axes]\n"run.seed" = [1, 2]\n',
        "campaign.overrides",
        "list of",
        name="camp-overrides-type",
    ),
    campaign(
        CAMPAIGN_HEAD + 'overrides = ["planar_front.tilt=50"]\n[axes]\n"run.seed" = [1, 2]\n',
        "planar_front.tilt = 50.0",
        "allowed > -10 and < 10",
        name="camp-overrides-range",
    ),
    campaign(CAMPAIGN_HEAD + "[axes]\n", "[axes] must name at least one", name="camp-no-axes"),
    campaign(
        CAMPAIGN_HEAD + '[axes]\n"run.seed" = [1, 2]\n[fits]\n"run.nope" = "power"\n',
        "fits.'run.nope'",
        "is not an axis",
        name="camp-fit-axis",
    ),
    campaign(
        CAMPAIGN_HEAD + '[axes]\n"run.seed" = [1, 2]\n[theory]\nbeta = 1\n',
        "[theory]",
        "valid: alpha, factors, label",
        name="camp-theory-key",
    ),
    # -- calibration CSVs -----------------------------------------------------------------------
    csv("pressure_pa,rate\n1e8,1e-11\n", "missing column", "rate_m_per_s", name="csv-column"),
    csv(
        "pressure_pa,rate_m_per_s\n1e8,1e-11\n2e8,\n3e8,3e-11\n",
        "d.csv:3",
        "rate_m_per_s is missing",
        name="csv-empty-cell",
    ),
    csv(
        "pressure_pa,rate_m_per_s\n1e8,1e-11\n-2e8,2e-11\n3e8,3e-11\n",
        "d.csv:3",
        "pressure_pa = -2e8",
        "allowed finite > 0",
        name="csv-negative",
    ),
    csv(
        "pressure_pa,rate_m_per_s\n1e8,1e-11\n2e8,0\n3e8,3e-11\n",
        "d.csv:3",
        "rate_m_per_s = 0",
        "> 0",
        name="csv-zero-rate",
    ),
    csv(
        "pressure_pa,rate_m_per_s\n1e8,abc\n2e8,2e-11\n3e8,3e-11\n",
        "d.csv:2",
        "'abc'",
        "not a number",
        name="csv-text",
    ),
    csv(
        "pressure_pa,rate_m_per_s\n1e8,nan\n2e8,2e-11\n3e8,3e-11\n",
        "d.csv:2",
        "nan",
        "finite",
        name="csv-nan",
    ),
    csv(
        "pressure_pa,rate_m_per_s\ninf,1e-11\n2e8,2e-11\n3e8,3e-11\n",
        "d.csv:2",
        "inf",
        "finite",
        name="csv-inf",
    ),
    csv(
        "pressure_pa,rate_m_per_s\n1e8,1e-11\n2e8,2e-11\n",
        "2 data point(s)",
        "at least 3",
        name="csv-two-points",
    ),
    csv("pressure_pa,rate_m_per_s\n", "0 data point(s)", "at least 3", name="csv-header-only"),
    csv("", "missing column", "no header", name="csv-empty"),
    csv(
        "pressure_pa,rate_m_per_s\n2e8,1e-11\n2e8,2e-11\n2e8,3e-11\n",
        "pressure_pa = 2e+08",
        "2 distinct pressures",
        name="csv-one-pressure",
    ),
    csv(
        "pressure_pa,rate_m_per_s\n100,1e-11\n200,2e-11\n300,3e-11\n",
        "100 .. 300",
        "look like MPa",
        "1e+08 .. 3e+08",
        name="csv-mpa",
    ),
    csv(b"\xff\xd8\xff\xe0JFIF", "d.csv", "not UTF-8", name="csv-binary"),
    Case(
        "csv-missing",
        lambda tmp: ["calibrate", str(tmp / "none.csv")],
        ("none.csv", "does not exist"),
    ),
    Case("csv-folder", lambda tmp: ["calibrate", str(tmp)], ("is a folder",)),
    # -- calibration options ----------------------------------------------------------------------
    options("--tolerance", "-0.01", expect=("--tolerance = -0.01", "0 < tolerance <= 1"), name="t"),
    options("--tolerance", "0", expect=("--tolerance = 0.0", "0 < tolerance"), name="tol-0"),
    options("--tolerance", "nan", expect=("--tolerance = nan", "0 < tolerance"), name="tol-nan"),
    options("--tolerance", "2", expect=("--tolerance = 2.0", "<= 1"), name="tol-2"),
    options("--pressures", "0", expect=("--pressures = 0", "1 .. 20"), name="pressures-0"),
    options("--pressures", "50", expect=("--pressures = 50", "1 .. 20"), name="pressures-50"),
    options(
        "--target-fit", "cubic", expect=("--target-fit", "'cubic'", "power"), name="target-fit"
    ),
    options("--pressures", "abc", expect=("--pressures", "invalid int", "'abc'"), name="p-abc"),
    options("--tolerance", "abc", expect=("--tolerance", "invalid float"), name="tol-abc"),
    options(
        "--config",
        str(EXAMPLES / "planar_front.toml"),
        expect=("indentation config", "run.scenario = 'planar_front'"),
        name="cal-config-scenario",
    ),
    options(
        "--config", "/nonexistent/base.toml", expect=("base.toml", "does not exist"), name="cal-cf"
    ),
    options(
        "--set",
        "indentation.pressure_pa=-1",
        expect=("indentation.pressure_pa = -1.0", "> 0"),
        name="cal-set",
    ),
]


def _bound_violations(meta: dict[str, Any], kind: Any) -> list[tuple[Any, str]]:
    """(value, allowed-text) beyond each declared bound of one field."""
    out = []
    if meta.get("gt") is not None:
        at = kind(meta["gt"])  # the bound itself is excluded
        out.append((at, f"> {meta['gt']:g}"))
    if meta.get("ge") is not None:
        below = meta["ge"] - 1 if kind is int else meta["ge"] - max(abs(meta["ge"]), 1.0) * 0.5
        out.append((kind(below), f">= {meta['ge']:g}"))
    if meta.get("lt") is not None:
        out.append((kind(meta["lt"]) if kind is int else float(meta["lt"]), f"< {meta['lt']:g}"))
    if meta.get("le") is not None:
        above = meta["le"] + 1 if kind is int else meta["le"] + max(abs(meta["le"]), 1.0)
        out.append((kind(above), f"<= {meta['le']:g}"))
    return out


def _generated() -> list[Case]:
    """A string for each numeric key, and a value beyond each bound, of every section."""
    cases: list[Case] = []
    sections = [(s, "planar_front") for s in COMMON_SECTIONS]
    sections += [(scenario_section(n), n) for n in scenario_names()]  # examples/<name>.toml
    for section, example in sections:
        hints = typing.get_type_hints(section)
        for f in dataclasses.fields(section):
            kind = hints[f.name]
            if typing.get_origin(kind) in (typing.Union, types.UnionType):
                kind = next(a for a in typing.get_args(kind) if a is not type(None))
            key = f"{section.section_name}.{f.name}"
            if key == "run.scenario":
                continue
            if kind in (int, float):
                noun = "an integer" if kind is int else "a number"
                cases.append(
                    example_with(
                        example,
                        {key: "12"},
                        f"{key} = '12'",
                        f"expected {noun}, not a string",
                        name=f"string-for-{key}",
                    )
                )
                for value, allowed in _bound_violations(dict(f.metadata), kind):
                    cases.append(
                        example_with(
                            example,
                            {key: value},
                            f"{key} = {value!r}",
                            "allowed",
                            allowed,
                            name=f"bound-{key}-{allowed}",
                        )
                    )
            elif kind is str and f.metadata.get("choices"):
                choices = ", ".join(repr(c) for c in f.metadata["choices"])
                cases.append(
                    example_with(
                        example,
                        {key: "nonsense"},
                        f"{key} = 'nonsense'",
                        f"one of {choices}",
                        name=f"choice-{key}",
                    )
                )
            elif kind is bool:
                cases.append(
                    example_with(
                        example,
                        {key: "false"},
                        f"{key} = 'false'",
                        "true or false",
                        name=f"bool-{key}",
                    )
                )
    return cases


CASES = HAND_WRITTEN + _generated()


def test_the_table_holds_at_least_150_distinct_cases():
    assert len(CASES) >= 150
    assert len({c.name for c in CASES}) == len(CASES)


def _run_in_process(argv: list[str], capsys) -> tuple[int, str]:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = int(exc.code or 0)
    return code, capsys.readouterr().err


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_bad_input_is_exit_2_with_a_clear_message(case, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = case.make(tmp_path)
    code, err = _run_in_process(argv, capsys)
    assert code == 2, err
    assert "Traceback" not in err
    for text in case.expect:
        assert text in err, f"{text!r} not in {err!r}"
    assert not (tmp_path / "out" / "meta.json").exists(), "nothing may run for bad input"


def test_memory_estimate_refuses_with_estimate_and_available(tmp_path, capsys, monkeypatch):
    import pfdem.driver.preflight as preflight

    monkeypatch.setattr(preflight, "available_memory_bytes", lambda: 2**26)
    for example, overrides in (
        ("planar_front", ["planar_front.length_cells=2000", "planar_front.width_cells=1000"]),
        ("indentation", ["indentation.cell_size_m=0.1e-6"]),  # 2.9e5 cells, ~0.27 GiB
        ("grain_on_plate", ["grain_on_plate.cell_size_m=1e-6"]),  # 8.7e4 cells, ~0.08 GiB
        ("packing", ["packing.cell_size_m=1.5e-6"]),  # 9.0e4 cells, ~0.08 GiB
    ):
        argv = ["run", str(EXAMPLES / f"{example}.toml"), "--out", str(tmp_path / example)]
        # max_steps=1: should the memory check not refuse, the step check does, before compute
        for o in [*overrides, "run.max_steps=1"]:
            argv += ["--set", o]
        code, err = _run_in_process(argv, capsys)
        assert code == 2, err
        assert "would need about" in err and "more than the 0.0625 GiB available" in err
        assert f"{example}.cell_size_m" in err and "diffusion_solver = 'amg'" in err
        assert not (tmp_path / example).exists()


def test_tilt_beyond_the_barrier_warns(caplog):
    from pfdem.config import load_config
    from pfdem.driver.preflight import check_config

    config = load_config(EXAMPLES / "planar_front.toml", ["planar_front.tilt=0.8"])
    warnings = check_config(config)
    assert len(warnings) == 1 and "2h/3 = 0.6667" in warnings[0] and "tilt = 0.8" in warnings[0]
    assert check_config(load_config(EXAMPLES / "planar_front.toml")) == []


@pytest.mark.parametrize(
    ("args", "content", "expect"),
    [
        (["run"], b"\x00\x01binary", "binary"),
        (["run", "--set", "run.end_time_s=abc"], None, "run.end_time_s = 'abc'"),
        (["calibrate"], b"pressure_pa,rate_m_per_s\n10,1e-11\n20,2e-11\n30,3e-11\n", "MPa"),
    ],
)
def test_real_subprocess_exit_2_without_traceback(tmp_path, args, content, expect):
    target = EXAMPLES / "planar_front.toml"
    if content is not None:
        target = tmp_path / "input"
        target.write_bytes(content)
    argv = [args[0], str(target), *args[1:], "--out", str(tmp_path / "out")]
    proc = subprocess.run(
        [sys.executable, "-m", "pfdem.cli", *argv], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 2, proc.stderr
    assert expect in proc.stderr and "Traceback" not in proc.stderr
