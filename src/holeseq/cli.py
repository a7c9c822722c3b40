"""The ``holeseq`` command line."""

from __future__ import annotations

import json
import math
import signal
import sys
import threading
import time
import warnings
from pathlib import Path

import click

from holeseq import nc, pipeline, validation
from holeseq.errors import (
    INTERRUPTS,
    HoleseqError,
    InputError,
    interrupt_pending,
    is_interrupt,
    quiet_unraisable,
    request_interrupt,
)
from holeseq.files import OutputSet
from holeseq.fixtures.sample import PanelSpec, panel_holes, panel_program
from holeseq.fixtures.thesis import format_table, run_thesis
from holeseq.fixtures.warmup import warm_up
from holeseq.machine import control_chosen, hole_axes, hole_poses, read_ini
from holeseq.machine.controllers import CONTROLLERS as CONTROLLER_NAMES
from holeseq.machine.model import Machine
from holeseq.motion import KERNEL_STRATEGIES, PATH_KINDS, STRATEGIES
from holeseq.motion.linuxcnc import joint_excess
from holeseq.motion.spec import BLENDS
from holeseq.motion.trajectory import trajectory
from holeseq.nc.modal import ModalState, firing_spec
from holeseq.pipeline.configurations import geometric_key
from holeseq.report.html import render_report
from holeseq.report.plot import plot_move
from holeseq.sequencing import METHODS
from holeseq.validation.calibration import FITS
from holeseq.validation.comparison import default_models, report_html
from holeseq.validation.trace import read_trace
from holeseq.version import __version__

WCS = ("x", "y", "z", "b", "c")


def _wcs(machine: Machine) -> tuple[str, ...]:
    """The names of a pose's coordinates: the tool tip and the rotary axes (lower case)."""
    return ("x", "y", "z", *(a.lower() for a in machine.rotary_names))


_machine_option = click.option(
    "--machine",
    "-m",
    "machine_path",
    type=click.Path(dir_okay=False),
    help="Machine file (TOML, or a LinuxCNC .ini); default: the bundled Table 5.3 machine.",
)


_program_controller_option = click.option(
    "--controller",
    type=click.Choice(list(CONTROLLER_NAMES)),
    default=None,
    help="Controller model (default: from the program: TRAORI -> sinumerik-traori, "
    "else sinumerik-rtliof).",
)


def _machine(path: str | None) -> Machine:
    if path is None:
        return Machine.default()
    if str(path).lower().endswith(".ini"):
        return read_ini(path)
    return Machine.from_toml(path)


def _firing_option(f):
    """--firing and --dialect: how the program is read."""
    f = click.option(
        "--dialect",
        type=click.Choice(list(nc.DIALECTS)),
        default=None,
        help="The program's dialect (default: from its extension; .nc/.txt/.cnc by content).",
    )(f)
    return click.option(
        "--firing",
        default=None,
        help="Comma-separated words that fire the laser, e.g. M64,M65,PERCUSS (replaces the "
        "machine file's [nc] firing and the dialect's defaults: Sinumerik G4,M64,M65,H,"
        "CYCLE81..CYCLE89; ISO and LinuxCNC G4,M62..M65).",
    )(f)


_force_option = click.option("--force", is_flag=True, help="Replace read-only output files too.")


def _read_job(program: str, machine: Machine, firing: str | None, dialect: str | None = None):
    """The program, read with the firing words of --firing, else of the machine file, in the
    --dialect given (else the file's)."""

    words = machine.firing
    if firing is not None:
        try:
            words = firing_spec([w for w in firing.split(",") if w.strip()] or [""]).words
        except ValueError as exc:
            raise click.BadParameter(str(exc), param_hint="--firing") from None
    return nc.read(program, dialect=dialect, firing=words, rotary=machine.rotary_names)


def _finite_option(param, v):
    """A number option that must be finite (click's ranges let nan and inf through)."""
    if v is not None and not math.isfinite(v):
        raise click.BadParameter(f"{v} is not a finite number", param=param)
    return v


def _time_limit_option(default: float | None, help: str):
    """--time-limit [s]: at least 0.1, finite (None: the command chooses)."""
    return click.option("--time-limit", default=default, show_default=default is not None,
                        type=click.FloatRange(min=0.1),
                        callback=lambda ctx, param, v: _finite_option(param, v),
                        help=help)  # fmt: skip


def _secs(v: float | None) -> str:
    """A time [s] for a table; "unknown" where the program does not say (a dwell of G4 F=R9)."""
    return "unknown" if v is None else f"{v:.2f}"


def _finite(data):
    """``data`` with every non-finite float as None (JSON has no NaN): unknown is null."""
    if isinstance(data, dict):
        return {k: _finite(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [_finite(v) for v in data]
    if isinstance(data, float) and not math.isfinite(data):
        return None
    return data


def _json_text(data: dict) -> str:
    """The JSON text of a summary: indented, unknown figures null (never NaN)."""
    return json.dumps(_finite(data), indent=2, allow_nan=False) + "\n"


def _echo_json(data: dict) -> None:
    click.echo(_json_text(data), nl=False)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "--version", prog_name="holeseq")
def cli() -> None:
    """Shorter cycle times for 5-axis percussion laser drilling.

    Reads a planner's NC program (Sinumerik, or ISO: Fanuc-style and LinuxCNC) or CSV hole
    list and the machine's data (a TOML machine file or a LinuxCNC INI), and inspects, times
    and re-orders the holes.
    """


# -- inspect --------------------------------------------------------------------------------
def _kinematics_data(job, machine: Machine, poses) -> dict:
    """The machine's chain, and how many holes its rotary axes could reach otherwise: other
    solutions of the same beam direction inside the travel (the other branch, whole turns of
    a limited axis); how many the control places (tool vectors, swivels)."""
    others = 0
    for p in poses:
        try:
            sols = machine.rotary_for_direction(machine.tool_direction(p), near=tuple(p[3:]))
        except ValueError:
            continue
        others += len(sols) > 1
    return {
        "kind": machine.kinematics,
        "chain": machine.chain.kind,
        "rotary_axes": [f"{r.axis} ({r.carrier})" for r in machine.chain.rotary],
        "holes_with_other_rotary_solutions": others,
        "control_chosen_holes": int(control_chosen(job).sum()),
    }


def inspect_data(job, machine: Machine) -> dict:
    """What `holeseq inspect` reports, as plain data."""
    poses = hole_poses(job, machine)
    axes = hole_axes(job, machine)
    lines = job.lines
    warnings = list(job.warnings)
    for i, a, v, side, lim in machine.reach_problems(axes):
        unit = machine.axes[a].unit
        where = f"line {lines[i]}" if lines else f"hole {i + 1}"
        warnings.append(f"{where}: {a} = {v:.6g} {unit} beyond the {side} travel {lim:g} {unit}")
    return {
        "program": str(job.path),
        "dialect": job.dialect,
        "machine": machine.name,
        "kinematics": _kinematics_data(job, machine, poses),
        "holes": job.n_holes,
        "groups": len(job.groups),
        "group_sizes": [len(g) for g in job.groups],
        "transformation": job.transformation,
        "orientation_mode": job.orientation_mode,
        "sections": _section_runs(job.sections),
        "firing_time_s": round(job.firing_time_s, 6),
        "firing_unknown_holes": job.firing_unknown,
        "other_dwell_s": round(job.other_dwell_s, 6),
        "firing_words": list(job.firing_words),
        "splits": [item.reason for kind, item in job.layout if kind == "separator"],
        "frames": _frames_data(job, poses),
        "pinned_groups": sorted(g + 1 for g in job.pinned_last),
        "workpiece_range": {
            k: [float(poses[:, j].min()), float(poses[:, j].max())]
            for j, k in enumerate(_wcs(machine))
        },
        "machine_range": {
            k: [float(axes[:, j].min()), float(axes[:, j].max())]
            for j, k in enumerate(machine.axis_names)
        },
        "warnings": warnings,
    }


def _frames_data(job, poses) -> list[dict]:
    """Per group under a frame: its frame words, whether holeseq computes it, and the tool
    direction a CYCLE800 swivel set (workpiece b, c [deg])."""
    out: list[dict] = []
    if not isinstance(job, nc.Program):
        return out  # a hole list has workpiece poses, no frames
    for g, members in enumerate(job.groups):
        h = job.holes[int(members[0])]
        written = list(ModalState.frames_of(h.state))
        # the frame in effect: the programmable frame's words, and the swivel's last CYCLE800
        words = [w for w in written if not w.startswith("CYCLE800")]
        swivels = [w for w in written if w.startswith("CYCLE800")]
        if h.frame.swivel is not None and swivels:
            words.append(swivels[-1])
        if not words:
            continue
        tool = poses[int(members[0]), 3:].tolist() if h.swivel_rotary else None
        out.append({"group": g + 1, "words": words, "unknown": bool(h.frame.unknown),
                    "tool_deg": tool})  # fmt: skip
    return out


def _section_runs(sections: list[tuple[str, str]]) -> list[dict]:
    """Runs of groups under the same transformation and orientation mode: ``groups``
    [first, last] (1-based)."""
    runs: list[dict] = []
    for g, (tr, ori) in enumerate(sections):
        if runs and (runs[-1]["transformation"], runs[-1]["orientation_mode"]) == (tr, ori):
            runs[-1]["groups"][1] = g + 1
        else:
            runs.append({"groups": [g + 1, g + 1], "transformation": tr, "orientation_mode": ori})
    return runs


@cli.command()
@click.argument("program", type=click.Path(dir_okay=False))
@click.option("--machine", "-m", "machine_path", type=click.Path(dir_okay=False),
              help="Machine file (TOML); default: the bundled Table 5.3 machine.")  # fmt: skip
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of a table.")
@_firing_option
def inspect(
    program: str, machine_path: str | None, as_json: bool, firing: str | None, dialect: str | None
) -> None:
    """Summarise an NC program or CSV hole list: holes, groups (stretches) and why the holes
    were split there, the firing words recognised, axis ranges in workpiece and machine
    coordinates, orientation mode, dwell, warnings (duplicates, reach)."""
    machine = _machine(machine_path)
    job = _read_job(program, machine, firing, dialect)
    data = inspect_data(job, machine)
    if as_json:
        _echo_json(data)
        return
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    con = Console()
    con.print(f"[bold]{data['program']}[/bold] ({data['dialect']}), machine {machine.name!r}")
    kin = data["kinematics"]
    con.print(
        f"kinematics {kin['kind']} ({kin['chain']}: {', '.join(kin['rotary_axes'])}); "
        f"{kin['holes_with_other_rotary_solutions']} hole(s) reachable with other rotary "
        "positions too (kept as programmed; optimize --configurations choose chooses them)",
        markup=False,
        highlight=False,
    )
    if kin["control_chosen_holes"]:
        con.print(
            f"{kin['control_chosen_holes']} hole(s) at rotary positions the control chooses "
            "(a tool vector, a swivel): each nearest the previous hole's, so a new order moves "
            "them; optimize --write-axes writes a Sinumerik vector's positions",
            markup=False,
            highlight=False,
        )
    sections = data["sections"]
    if len(sections) == 1:
        con.print(
            f"{data['holes']} holes in {data['groups']} group(s) {data['group_sizes']}; "
            f"transformation {data['transformation']}, orientation mode "
            f"{data['orientation_mode']}"
        )
    else:
        con.print(f"{data['holes']} holes in {data['groups']} group(s) {data['group_sizes']}")
        for r in sections:
            a, b = r["groups"]
            con.print(
                f"groups {a}-{b}: transformation {r['transformation']}, orientation mode "
                f"{r['orientation_mode']}"
            )
    unknown = data["firing_unknown_holes"]
    con.print(
        f"firing (dwell) {data['firing_time_s']:.3f} s"
        + (f" + unknown in {unknown} hole(s)" if unknown else "")
        + f"; other dwell {data['other_dwell_s']:.3f} s"
    )
    if data["firing_words"]:
        con.print("firing words: " + ", ".join(data["firing_words"]), markup=False)
    for k, why in enumerate(data["splits"], 1):
        con.print(f"split {k}: {why}", markup=False, highlight=False, soft_wrap=True)
    for f in data["frames"]:
        tool = f" — tool at b {f['tool_deg'][0]:.3f}, c {f['tool_deg'][1]:.3f} deg" if f[
            "tool_deg"] else ""  # fmt: skip
        con.print(f"group {f['group']}: frame {'; '.join(f['words'])}{tool}"
                  + (" (not computed: timed without it)" if f["unknown"] else ""),
                  markup=False, highlight=False, soft_wrap=True)  # fmt: skip
    if data["pinned_groups"]:
        con.print("last hole kept last in group(s) " + ", ".join(map(str, data["pinned_groups"]))
                  + ": the next group keeps an axis where it leaves it", markup=False)  # fmt: skip
    t = Table(title="axis ranges")
    for col in ("workpiece", "min", "max", "machine", "min ", "max "):
        t.add_column(col, justify="right")
    for k, a in zip(_wcs(machine), machine.axis_names, strict=True):
        w, q = data["workpiece_range"][k], data["machine_range"][a]
        unit = machine.axes[a].unit
        t.add_row(
            escape(f"{k} [{unit}]"), f"{w[0]:.3f}", f"{w[1]:.3f}", escape(f"{a} [{unit}]"),
            f"{q[0]:.3f}", f"{q[1]:.3f}",
        )  # fmt: skip
    con.print(t)
    if data["warnings"]:
        con.print(f"[yellow]{len(data['warnings'])} warning(s):[/yellow]")
        for w in data["warnings"][:20]:
            con.print(f"  {w}", markup=False, highlight=False)
        if len(data["warnings"]) > 20:
            con.print(f"  ... and {len(data['warnings']) - 20} more (see --json)")
    else:
        con.print("no warnings")


# -- move -----------------------------------------------------------------------------------
def _pose(text: str, option: str) -> list[float]:

    parts = text.replace(" ", "").split(",")
    if len(parts) != 5:
        raise InputError(
            f"{option} {text!r}: give five numbers x,y,z and the two rotary axes [mm, deg]"
        )
    out = []
    for name, p in zip(WCS, parts, strict=True):
        try:
            v = float(p)
        except ValueError:
            raise InputError(f"{option} {text!r}: {name} = {p!r} is not a number") from None
        if not math.isfinite(v):
            raise InputError(f"{option} {text!r}: {name} = {p!r} is not finite")
        out.append(v)
    return out


def move_data(traj) -> dict:
    """What `holeseq move --json` prints."""
    return {
        "duration_s": traj.duration,
        "strategy": traj.strategy,
        "path": traj.path,
        "limiting_axis": traj.limiting_axis,
        "fallback": traj.fallback,
        "ratios": traj.peak_ratios(),
        "from": traj.workpiece[0].tolist(),
        "to": traj.workpiece[-1].tolist(),
        "machine_from": traj.axes[0].tolist(),
        "machine_to": traj.axes[-1].tolist(),
    }


@cli.command()
@_machine_option
@click.option(
    "--from",
    "p_from",
    required=True,
    metavar="x,y,z,r1,r2",
    help="Start hole: the tool tip in workpiece coordinates [mm] and the machine's two "
    "rotary axes in their order (B, C on the thesis' machine) [deg].",
)
@click.option(
    "--to",
    "p_to",
    required=True,
    metavar="x,y,z,r1,r2",
    help="End hole, as --from.",
)
@click.option(
    "--strategy",
    "-s",
    default="s3",
    show_default=True,
    type=click.Choice(list(STRATEGIES)),
    help="Timing law (s4: time-optimal along the path, linear programs; linuxcnc: LinuxCNC "
    "2.9's G0 in TCP mode).",
)
@click.option(
    "--path",
    "-p",
    "path_kind",
    default="tcp-great-circle",
    show_default=True,
    type=click.Choice(list(PATH_KINDS)),
    help="Path geometry (s1 plans in joint space and ignores it).",
)
@click.option("--json", "as_json", is_flag=True, help="Print JSON.")
@click.option(
    "--trace", type=click.Path(dir_okay=False), help="Write the sampled trajectory as CSV."
)
@click.option(
    "--dt",
    default=0.002,
    show_default=True,
    type=click.FloatRange(min=1e-6),
    help="Sampling period of --trace and --plot [s].",
)
@click.option("--plot", type=click.Path(dir_okay=False),
              help="Write a figure of the move (PNG).")  # fmt: skip
@click.option("--blend", type=click.Choice(list(BLENDS)), default="G64", show_default=True,
              help="LinuxCNC's blending mode (strategy linuxcnc).")  # fmt: skip
def move(machine_path, p_from, p_to, strategy, path_kind, as_json, trace, dt, plot, blend) -> None:
    """Time one hole-to-hole move: duration, limiting axis and peak/limit ratios per axis."""

    machine = _machine(machine_path)
    p0, p1 = _pose(p_from, "--from"), _pose(p_to, "--to")
    machine.check_reach([p0, p1])
    opts = {"blend": blend} if strategy == "linuxcnc" else {}
    traj = trajectory(machine, p0, p1, strategy, path_kind, dt=min(dt, 0.0005), **opts)
    data = move_data(traj)
    if strategy == "linuxcnc":
        data["joint_limit_excess"] = joint_excess(machine, p0, p1, blend)
    if trace or plot:
        coarse = trajectory(machine, p0, p1, strategy, path_kind, dt=dt, **opts)
        if trace:
            coarse.to_csv(trace)
        if plot:
            plot_move(coarse, plot)
    if as_json:
        _echo_json(data)
        return
    click.echo(
        f"{strategy} on {data['path']}: {data['duration_s'] * 1000:.3f} ms, "
        f"limiting axis {data['limiting_axis']}"
        + (f" (axis interpolation: {data['fallback']})" if data["fallback"] else "")
    )
    click.echo("axis  velocity  acceleration  jerk   (peak / limit)")
    for a, r in data["ratios"].items():
        flag = "  > limit" if max(r.values()) > 1.001 else ""
        click.echo(
            f"{a:>4}  {r['velocity']:8.4f}  {r['acceleration']:12.4f}  {r['jerk']:6.4f}{flag}"
        )


# -- optimize / estimate ------------------------------------------------------------------
_STRATEGY = click.Choice(list(KERNEL_STRATEGIES))
_PATH = click.Choice(list(PATH_KINDS))


@cli.command()
@click.argument("program", type=click.Path(dir_okay=False))
@_machine_option
@click.option(
    "--output",
    "-o",
    required=True,
    type=click.Path(dir_okay=False),
    help="The re-ordered program (written only once verified).",
)
@click.option(
    "--strategy",
    type=_STRATEGY,
    default=None,
    help="Timing law; default: from the program (TRAORI -> s3, none -> s1).",
)
@click.option(
    "--path",
    "path_kind",
    type=_PATH,
    default=None,
    help="Path; default: from the orientation mode (ORIWKS -> great circle).",
)
@click.option(
    "--method",
    default="best",
    show_default=True,
    type=click.Choice(list(METHODS)),
    help="Sequencer.",
)
@_time_limit_option(
    None,
    "Search time [s], shared by the groups; default: 3 s + 2 ms a hole, "
    "at most 30 s (each group's bound stops once its order is proven within "
    "0.1 %). Timing the moves comes on top (with --configurations choose, three times: "
    "~2 s each for 500 holes).",
)
@click.option(
    "--start",
    default="program",
    show_default=True,
    help="program (the approach move counts), free, or hole:N.",
)
@click.option("--end", default="free", show_default=True, help="free or hole:N.")
@click.option("--report", type=click.Path(dir_okay=False), help="Write an HTML report.")
@click.option(
    "--json", "json_path", type=click.Path(dir_okay=False), help="Write the summary as JSON."
)
@click.option("--seed", default=0, show_default=True, help="Seed of the randomised searches.")
@click.option("--quiet", "-q", is_flag=True, help="No progress bars, no table.")
@click.option("--overwrite-input", is_flag=True, help="Allow OUTPUT to be PROGRAM itself.")
@_force_option
@_program_controller_option
@click.option(
    "--time-optimal",
    is_flag=True,
    help="Also re-time the result with s4: what a time-optimal controller would take.",
)
@click.option(
    "--configurations",
    type=click.Choice(["program", "choose"]),
    default="program",
    show_default=True,
    help="Rotary solutions: as programmed, or chosen with the order (each hole's other "
    "solutions of the same tool direction inside the axes' travel; holes programmed by "
    "rotary axis words under TRAORI/G43.4, vectors with --write-axes, a hole list's rows; "
    "the rewrite is verified geometrically).",
)
@click.option(
    "--write-axes",
    is_flag=True,
    help="Write Sinumerik tool vectors (A3 B3 C3) as the rotary axis positions timed (or "
    "chosen, with --configurations choose). Otherwise the control chooses them along the "
    "written order, and the travel and bound say what that costs.",
)
@_firing_option
def optimize(
    program,
    machine_path,
    output,
    strategy,
    path_kind,
    method,
    time_limit,
    start,
    end,
    report,
    json_path,
    seed,
    quiet,
    overwrite_input,
    controller,
    time_optimal,
    firing,
    dialect,
    force,
    configurations,
    write_axes,
) -> None:
    """Re-order the holes of PROGRAM (within their groups) for the shortest travel time,
    write the verified program to OUTPUT, and report before / after / bound."""

    if quiet:  # --quiet means quiet: no library warnings (matplotlib's among them) either
        warnings.simplefilter("ignore")
    # every output checked before any work: none is an input or another output, every folder
    # is writable, no read-only file or special file is replaced (files.OutputSet)
    inputs = {"machine file": machine_path}
    if not overwrite_input:
        inputs["input program"] = program
    outputs = OutputSet({"-o": output, "--json": json_path, "--report": report}, inputs, force)
    t_read = time.perf_counter()
    machine = _machine(machine_path)
    job = _read_job(program, machine, firing, dialect)
    read_s = time.perf_counter() - t_read
    try:
        res = pipeline.optimize(
            job,
            machine,
            strategy=strategy,
            path=path_kind,
            method=method,
            time_limit=time_limit,
            start=start,
            end=end,
            seed=seed,
            quiet=quiet,
            compare=report is not None,
            time_optimal=time_optimal,
            controller=controller,
            configurations=configurations,
            write_axes=write_axes,
        )
    except INTERRUPTS as exc:
        if not is_interrupt(exc):
            raise
        click.echo("holeseq: interrupted before any order was found; nothing written", err=True)
        raise SystemExit(130) from None
    t_write = time.perf_counter()
    with outputs:  # all outputs or none: staged first, renamed together at the end
        # VerificationError unless the same job (geometrically, where solutions changed)
        rotary = {**res.axes_written, **res.rotary}
        key = geometric_key(res.machine) if rotary else None
        text, rep = nc.render(job, res.order, rotary=rotary or None, pose_key=key)
        outputs.stage("-o", text, job.encoding)
        s = res.summary()
        s["interrupted"] = bool(s["interrupted"] or interrupt_pending())
        s["read_s"] = read_s
        # rendering, verifying and staging the program (the JSON and report after it)
        s["write_s"] = time.perf_counter() - t_write
        s["verified"] = True
        s["output"] = str(output)
        note = f"verified: the same {rep.holes} holes in {rep.groups} group(s), every firing block"
        if json_path:
            outputs.stage("--json", _json_text(s))
        if report:
            outputs.stage("--report", render_report(res, job, note, s))
        outputs.commit()
    _warn_joints(s)
    if not quiet:
        _print_summary(s)
    if res.interrupted or interrupt_pending():  # also one swallowed in compiled code
        click.echo("holeseq: interrupted: wrote the best verified order found so far", err=True)
        raise SystemExit(130)


def _warn_joints(d: dict) -> None:
    """One line on stderr when a LinuxCNC program will overdrive a joint (it does not check)."""
    w = d.get("joint_limit_warnings")
    if w and w["moves"]:
        first = w["first"][0]
        click.echo(
            f"holeseq: warning: {w['moves']} move(s) drive a joint beyond its [JOINT_*] limit "
            f"(LinuxCNC does not check); worst {w['worst_ratio']:.2f}x, first: move "
            f"{first['move']}, joint {first['axis']}",
            err=True,
        )


def _print_summary(s: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    t = Table(title=f"holeseq optimize ({s['strategy']} on {s['path']}, {s['method']})")
    t.add_column("")
    t.add_column("planner's order", justify="right")
    t.add_column("optimized", justify="right")
    t.add_row("travel \\[s]", f"{s['original_travel_s']:.2f}", f"{s['optimized_travel_s']:.2f}")
    t.add_row("cycle \\[s]", _secs(s["original_cycle_s"]), _secs(s["optimized_cycle_s"]))
    con = Console()
    con.print(t)
    con.print(
        f"{s['holes']} holes, {s['groups']} group(s): travel {s['reduction_pct']:.1f} % shorter; "
        + (
            f"lower bound {s['lower_bound_s']:.2f} s (at most {s['gap_pct']:.2f} % from optimal); "
            if s["gap_pct"] is not None
            else "no lower bound for this timing; "
        )
        + f"firing {s['firing_time_s']:.2f} s"
        + (
            f" + unknown in {s['firing_unknown_holes']} hole(s)"
            if s.get("firing_unknown_holes")
            else ""
        ),
        highlight=False,
    )
    if s.get("time_optimal_travel_s") is not None:
        con.print(
            f"time-optimal trajectories (s4) on this order: {s['time_optimal_travel_s']:.2f} s "
            f"travel, {s['time_optimal_pct']:.1f} % less than the controller's",
            highlight=False,
        )
    if s.get("configurations") == "choose":
        vectors = s["holes"] - s["configuration_alternatives"]
        con.print(
            f"rotary solutions chosen: {s['configurations_changed']} of "
            f"{s['configuration_alternatives']} holes with alternatives at another one"
            + (f" ({s['program_configurations_travel_s']:.2f} s with the programmed ones)"
               if s["program_configurations_travel_s"] is not None else "")
            + (f"; {vectors} hole(s) keep theirs (a tool vector without --write-axes: the "
               "control chooses; or machine axes, a swivel, an axis left by an earlier block)"
               if vectors else ""),
            highlight=False,
        )  # fmt: skip
    if s.get("control_chosen_holes"):
        con.print(
            f"{s['control_chosen_holes']} hole(s) at rotary positions the control chooses (a "
            "tool vector, a swivel): timed as it takes them along the written order, each "
            "nearest the previous hole's; the bound holds for every choice"
            + ("" if s.get("write_axes") else "; --write-axes writes a vector's positions"),
            highlight=False,
        )
    con.print(f"wrote {s['output']} (verified)", highlight=False)


@cli.command()
@click.argument("program", type=click.Path(dir_okay=False))
@_machine_option
@click.option(
    "--strategy",
    type=click.Choice(list(STRATEGIES)),
    default=None,
    help="Timing law (default: auto; s4 = a time-optimal controller, ~20 ms a move).",
)
@click.option("--path", "path_kind", type=_PATH, default=None, help="Path (default: auto).")
@_program_controller_option
@click.option("--json", "as_json", is_flag=True, help="Print JSON.")
@_firing_option
def estimate(program, machine_path, strategy, path_kind, controller, as_json, firing,
             dialect) -> None:  # fmt: skip
    """Cycle-time estimate of PROGRAM as it stands: travel in program order + firing + the
    control's time between blocks."""

    machine = _machine(machine_path)
    job = _read_job(program, machine, firing, dialect)
    d = pipeline.estimate(job, machine, strategy=strategy, path=path_kind, controller=controller)
    _warn_joints(d)
    if as_json:
        _echo_json(d)
        return
    click.echo(
        f"{d['holes']} holes: travel {d['travel_s']:.2f} s + firing {d['firing_time_s']:.2f} s "
        f"= cycle {_secs(d['cycle_s'])} s ({d['strategy']} on {d['path']}: {d['timing_reason']}); "
        f"mean move {d['mean_move_s'] * 1000:.1f} ms, slowest {d['slowest_move_s'] * 1000:.1f} ms"
    )  # fmt: skip


# -- validate / calibrate -------------------------------------------------------------------
_trace_options = [
    click.option("--trace", "trace_path", required=True, type=click.Path(dir_okay=False),
                 help="Measured axis trace: CSV with a header (t, X, Y, Z, B, C) or "
                 "halsampler output; .gz is read too."),
    click.option("--columns", help="Columns of t,X,Y,Z,B,C (names or 0-based indices)."),
    click.option("--units", help="Units of the trace, e.g. 'ms,mm,deg' (default s, mm, deg)."),
]  # fmt: skip


def _with_trace_options(f):
    for opt in reversed(_trace_options):
        f = opt(f)
    return f


@cli.command()
@_machine_option
@_with_trace_options
@click.option("--models", help="Comma-separated models: s1 s2 s3 s4 linuxcnc-G61 linuxcnc-G64 "
              "(default: s1-s4, and linuxcnc-G61/G64 for a LinuxCNC machine).")  # fmt: skip
@click.option("--path", "path_kind", type=_PATH, default="tcp-great-circle", show_default=True,
              help="Path of s2-s4.")  # fmt: skip
@click.option("--json", "json_path", type=click.Path(dir_okay=False), help="Write JSON here.")
@click.option("--report", type=click.Path(dir_okay=False), help="Write an HTML report.")
@_force_option
def validate(machine_path, trace_path, columns, units, models, path_kind, json_path, report,
             force):  # fmt: skip
    """Compare the timing models with a measured trace: per model the error of every
    rest-to-rest move, as in the thesis' Table 4.2 (all, slowest, median, fastest moves)."""

    outputs = OutputSet({"--json": json_path, "--report": report},
                        {"machine file": machine_path, "trace": trace_path}, force)  # fmt: skip
    machine = _machine(machine_path)
    tr = read_trace(trace_path, columns, units, machine.axis_names)
    avail = default_models(machine, path_kind, linuxcnc=True)
    chosen = default_models(machine, path_kind)
    if models:
        chosen = {}
        for name in (x.strip() for x in models.split(",")):
            if name not in avail:
                raise InputError(f"--models: unknown model {name!r} (known: {', '.join(avail)})")
            chosen[name] = avail[name]
    v = validation.validate(machine, tr, chosen)
    if not v.moves:
        raise InputError("no rest-to-rest move found in the trace", path=trace_path)
    summ = {"trace": str(trace_path), "machine": machine.name, **v.summary()}
    with outputs:
        if json_path:
            outputs.stage("--json", _json_text(summ))
        if report:
            outputs.stage("--report", report_html(v, machine, str(trace_path)))
        outputs.commit()
    groups = {k: i.size for k, i in v.groups().items()}
    click.echo(f"{len(v.moves)} moves, sampled every {v.period * 1e3:.2f} ms"
               f"{'; models timed as the noisy trace sees them' if v.noise_corrected else ''}; "
               f"matured early (no limit reached): {int(v.matured.sum())}")  # fmt: skip
    click.echo(f"{'model':<14}" + "".join(f"{g + f' ({n})':>22}" for g, n in groups.items())
               + "   model - measured [ms], mean ± std")  # fmt: skip
    for name, row in v.table().items():
        click.echo(f"{name:<14}" + "".join(
            f"{row[g]['mean_ms']:>+12.2f} ± {row[g]['std_ms']:<7.2f}" for g in groups))  # fmt: skip


@cli.command()
@_machine_option
@_with_trace_options
@click.option(
    "--controller",
    type=click.Choice(list(CONTROLLER_NAMES)),
    default="sinumerik-traori",
    show_default=True,
    help="Controller model to fit.",
)
@click.option(
    "--path",
    "path_kind",
    type=_PATH,
    default="tcp-great-circle",
    show_default=True,
    help="The program's orientation path (for the controllers that follow it).",
)
@click.option(
    "--blend",
    type=click.Choice(list(BLENDS)),
    default=None,
    help="LinuxCNC's blending mode of the trace (controller linuxcnc; default G64).",
)
@click.option("--fit", type=click.Choice(list(FITS)), default="limits",
              show_default=True, help="Fit the axes' limits, or the G00 factors.")  # fmt: skip
@click.option("--output", "-o", required=True, type=click.Path(dir_okay=False),
              help="The calibrated machine file (TOML) to write.")  # fmt: skip
@click.option("--json", "json_path", type=click.Path(dir_okay=False), help="Write JSON here.")
@_force_option
def calibrate(machine_path, trace_path, columns, units, controller, path_kind, blend, fit,
              output, json_path, force):  # fmt: skip
    """Fit the effective limits (or G00 factors) that make a controller model match a
    measured trace; write the machine file and report the error before and after."""

    outputs = OutputSet({"-o": output, "--json": json_path},
                        {"machine file": machine_path, "trace": trace_path}, force)  # fmt: skip
    machine = _machine(machine_path)
    tr = read_trace(trace_path, columns, units, machine.axis_names)
    try:
        cal = validation.calibrate(machine, tr, controller, path=path_kind, blend=blend, fit=fit)
    except ValueError as exc:
        raise InputError(str(exc), path=trace_path) from None
    summ = cal.summary()
    with outputs:
        outputs.stage("-o", cal.machine.to_toml())
        if json_path:
            outputs.stage("--json", _json_text(summ))
        outputs.commit()
    b, a = summ["before"], summ["after"]
    click.echo(f"{controller} on {summ['moves']} moves: error {b['mean_ms']:+.2f} ± "
               f"{b['std_ms']:.2f} ms -> {a['mean_ms']:+.2f} ± {a['std_ms']:.2f} ms")  # fmt: skip
    kept = []
    for k, p in summ["parameters"].items():
        if abs(p["fitted"] / p["start"] - 1) <= 1e-6:
            kept += [] if p["determined"] else [k]
        else:
            sure = "" if p["determined"] else ", weakly determined"
            click.echo(f"  {k}: {p['start']:.6g} -> {p['fitted']:.6g} "
                       f"(± {100 * p['uncertainty']:.2g} %{sure})")  # fmt: skip
    if kept:
        click.echo(f"  not determined by the trace, kept as given: {', '.join(kept)}")
    click.echo(f"wrote {output}")


@cli.command("warm-up")
def warm_up_command() -> None:
    """Compile the numerical kernels once (about 40 s on a fresh install, seconds after), so
    that the first real run does not spend its time compiling; `make` does it for you."""

    click.echo(f"holeseq: kernels ready in {warm_up():.1f} s")


# -- bench ----------------------------------------------------------------------------------
@cli.group()
def bench() -> None:
    """Reproduce published results."""


@bench.command("thesis")
@click.option(
    "--data",
    type=click.Path(file_okay=False),
    help="Folder holding pr136.tsp, pr226.tsp, pr439.tsp (default: the package's own copy).",
)
@_time_limit_option(10.0, "Search time per method and part [s].")
@click.option("--seed", default=0, show_default=True, help="Seed of the random Z, B, C.")
@click.option("--json", "as_json", is_flag=True, help="Print JSON rows instead of the table.")
def bench_thesis(data, time_limit, seed, as_json) -> None:
    """Section 5.3 / Table 5.4: TSPLIB parts with random Z, B, C, Table 5.3 limits, s3 costs;
    zig-zag, nearest neighbour (eq. 5.2), chained 2-opt, best and the lower bound."""

    rows = run_thesis(data, time_limit=time_limit, seed=seed, quiet=as_json)
    if as_json:
        _echo_json({"rows": rows})
    else:
        click.echo(format_table(rows))


# -- sample ---------------------------------------------------------------------------------
@cli.group()
def sample() -> None:
    """Write sample parts."""


@sample.command("panel")
@click.option("--holes", "-n", default=1500, show_default=True, type=click.IntRange(2, 200000),
              help="Number of holes.")  # fmt: skip
@click.option("--seed", default=0, show_default=True, help="Seed of the position scatter.")
@click.option("--output", "-o", required=True, type=click.Path(dir_okay=False),
              help="Output file: .mpf (Sinumerik program), .ngc (LinuxCNC), .tap/.nc (ISO, "
                   "G43.4) or .csv (hole list).")  # fmt: skip
@_machine_option
def sample_panel(holes: int, seed: int, output: str, machine_path: str | None) -> None:
    """A combustor panel: a curved sheet with rows of film-cooling holes at compound angles
    (four angle families), in the planner's zig-zag order with firing blocks, split in two
    groups by a retract over a clamp bar. With --machine, programmed for that machine: its
    rotary addresses and, per hole, the rotary solution a CAM post would choose."""

    machine = _machine(machine_path)
    spec = PanelSpec(holes=holes, seed=seed)
    out = Path(output)
    if out.suffix.lower() == ".csv":
        poses, _, grp = panel_holes(spec, machine)
        rows = ["id,x,y,z," + ",".join(a.lower() for a in machine.rotary_names) + ",group"]
        rows += [
            f"{i + 1},{p[0]:.3f},{p[1]:.3f},{p[2]:.3f},{p[3]:.3f},{p[4]:.3f},{g}"
            for i, (p, g) in enumerate(zip(poses, grp, strict=True))
        ]
        text = "\n".join(rows) + "\n"
    else:
        ext = out.suffix.lower()
        dialect = (
            "linuxcnc"
            if ext == ".ngc"
            else "iso"
            if ext in (".tap", ".iso", ".gcode", ".nc")
            else "sinumerik"
        )
        text = panel_program(spec, name=out.stem.upper(), machine=machine, dialect=dialect)
    nc.atomic_write(out, text)
    click.echo(f"wrote {out} ({holes} holes)")


def main(argv: list[str] | None = None) -> int:
    """Entry point: user errors print one line and exit 2, internal errors exit 1, Ctrl-C and
    SIGTERM exit 130."""

    old = {}
    hook, sys.unraisablehook = sys.unraisablehook, quiet_unraisable
    if threading.current_thread() is threading.main_thread():
        # SIGTERM is handled like Ctrl-C: the same saving, the same cleanup
        for sig in (signal.SIGINT, signal.SIGTERM):
            if signal.getsignal(sig) is not signal.SIG_IGN:
                old[sig] = signal.signal(sig, request_interrupt)
    try:
        return _main(argv)
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
        sys.unraisablehook = hook


def _main(argv: list[str] | None) -> int:
    try:
        cli.main(args=argv, prog_name="holeseq", standalone_mode=False)
    except HoleseqError as exc:
        click.echo(f"holeseq: error: {exc}", err=True)
        return 2
    except click.exceptions.Abort:
        click.echo("holeseq: interrupted", err=True)
        return 130
    except click.ClickException as exc:  # a bad option or argument: one line too
        hint = ""
        if isinstance(exc, click.UsageError) and exc.ctx is not None:
            hint = f" (see {exc.ctx.command_path} --help)"
        click.echo(f"holeseq: error: {exc.format_message()}{hint}", err=True)
        return 2
    except BrokenPipeError:
        return 0
    except SystemExit as exc:  # a command's own exit status (130 after an interrupt)
        return exc.code if isinstance(exc.code, int) else 1
    except BaseException as exc:
        if is_interrupt(exc):
            click.echo("holeseq: interrupted", err=True)
            return 130
        if not isinstance(exc, Exception):
            raise  # SystemExit and the like
        # a bug; keep it one line for the planner
        if "HOLESEQ_DEBUG" in __import__("os").environ:
            raise
        click.echo(
            f"holeseq: internal error: {type(exc).__name__}: {exc} "
            "(set HOLESEQ_DEBUG=1 for a traceback)",
            err=True,
        )
        return 1
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

__all__ = ["cli", "inspect_data", "main"]
