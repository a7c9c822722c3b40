"""The optimize report: one self-contained HTML file (plotly's JavaScript embedded, no network)
with a static PNG of the tool paths beside the interactive view."""

from __future__ import annotations

import base64
import html
import io
from pathlib import Path

import numpy as np

from holeseq.files import atomic_write
from holeseq.pipeline.optimizer import OptimizeResult

__all__ = ["render_report", "write_report"]


def _secs(v: float | None) -> str:
    """A cycle time [s]; unknown where a hole's dwell time is not in the program."""
    return "unknown (a dwell time is not in the program)" if v is None else f"{v:.2f} s"


def _timing_text(s: dict) -> str:
    """The timing sentence: one strategy and path, or one per section of groups."""
    sections = s.get("sections") or [{"groups": [1, s["groups"]], **s}]
    parts = [
        ("" if len(sections) == 1 else f"groups {r['groups'][0]}-{r['groups'][1]}: ")
        + f"strategy <b>{_esc(r['strategy'])}</b> on path <b>{_esc(r['path'])}</b> "
        f"({_esc(r['timing_reason'])})"
        for r in sections
    ]
    return "; ".join(parts)


def _esc(x) -> str:
    return html.escape(str(x))


def _path_points(res: OptimizeResult, order: np.ndarray) -> np.ndarray:
    """Tool-tip polyline of an order (approach first, if any), shape (m, 3)."""
    pts = res.poses[order, :3]
    if res.approach is not None:
        pts = np.vstack([res.approach[:3], pts])
    return pts


def _static_png(res: OptimizeResult) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import cm, colors, ticker
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    fig = plt.figure(figsize=(13, 5.6))
    vmax = float(max(res.original_move_s.max(initial=0), res.optimized_move_s.max(initial=0)))
    norm = colors.LogNorm(vmin=max(1e-3, vmax / 1000), vmax=max(vmax, 1e-3))
    for k, (title, order, moves) in enumerate(
        (
            ("planner's order", res.original_order, res.original_move_s),
            ("optimized", res.order, res.optimized_move_s),
        )
    ):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        pts = _path_points(res, order)
        segs = np.stack([pts[:-1], pts[1:]], axis=1)
        lc = Line3DCollection(segs, cmap=cm.viridis, norm=norm, linewidths=1.4)
        lc.set_array(np.maximum(moves, norm.vmin))
        if segs.shape[0]:  # one hole and no approach: no move to draw
            ax.add_collection3d(lc)
        p = res.poses
        ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=0.6, c="0.6", alpha=0.5, depthshade=False)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        flat = hi - lo < 1e-9  # a single point, or a flat part: give the axis some extent
        lo, hi = np.where(flat, lo - 1.0, lo), np.where(flat, hi + 1.0, hi)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_title(f"{title}: {moves.sum():.1f} s travel")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_zlabel("z [mm]")
    cb = fig.colorbar(cm.ScalarMappable(norm=norm, cmap=cm.viridis), ax=fig.axes, shrink=0.7,
                      label="move time [s]")  # fmt: skip
    # plain numbers (0.01, 0.1, 1), not mathtext powers of ten: easier to read, and the first
    # mathtext label costs 0.25 s of every report (its parser is built then)
    cb.ax.yaxis.set_major_formatter(ticker.FuncFormatter(lambda v, _pos: f"{v:g}"))
    cb.ax.yaxis.set_minor_formatter(ticker.NullFormatter())
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()


def _chain_text(m) -> str:
    """The machine's kinematics in words: its rotary axes and their carriers, and a named
    kind's offsets."""
    axes = ", ".join(f"{r.axis} turns the {r.carrier}" for r in m.chain.rotary)
    offs = ", ".join(f"{k} = {v:g}" for k, v in m.offsets.items())
    return axes + (f"; offsets {offs} mm" if offs else "")


def _figures(res: OptimizeResult) -> list[str]:
    import plotly.graph_objects as go
    import plotly.io as pio
    from plotly.subplots import make_subplots

    out = []
    p = res.poses
    span = float(np.ptp(p[:, :3], axis=0).max()) or 1.0
    d = res.machine.tool_direction(p) * 0.04 * span
    fig = make_subplots(rows=1, cols=2, specs=[[{"type": "scene"}, {"type": "scene"}]],
                        subplot_titles=("planner's order", "optimized"))  # fmt: skip
    vmax = float(max(res.original_move_s.max(initial=0), res.optimized_move_s.max(initial=0)))
    for col, (order, moves) in enumerate(
        ((res.original_order, res.original_move_s), (res.order, res.optimized_move_s)), 1
    ):
        pts = _path_points(res, order)
        color = np.concatenate([[moves[0] if moves.size else 0.0], moves])
        fig.add_trace(go.Scatter3d(
            x=pts[:, 0], y=pts[:, 1], z=pts[:, 2], mode="lines",
            line=dict(color=color, colorscale="Viridis", cmin=0, cmax=vmax, width=3,
                      colorbar=dict(title="move [s]", x=1.02) if col == 2 else None),
            name="tool path", hovertemplate="move ending here: %{line.color:.3f} s<extra></extra>",
            showlegend=False,
        ), row=1, col=col)  # fmt: skip
        seg = np.full((3 * len(p), 3), np.nan)
        seg[0::3] = p[:, :3]
        seg[1::3] = p[:, :3] + d
        fig.add_trace(go.Scatter3d(
            x=seg[:, 0], y=seg[:, 1], z=seg[:, 2], mode="lines",
            line=dict(color="firebrick", width=2), name="drilling direction",
            hoverinfo="skip", showlegend=col == 1,
        ), row=1, col=col)  # fmt: skip
        moved = np.array(sorted(res.rotary), dtype=np.int64)
        if col == 2 and moved.size:  # holes at another rotary solution than programmed
            fig.add_trace(go.Scatter3d(
                x=p[moved, 0], y=p[moved, 1], z=p[moved, 2], mode="markers",
                marker=dict(symbol="diamond", size=4, color="darkorange"),
                name="another rotary solution", hoverinfo="skip",
            ), row=1, col=col)  # fmt: skip
    fig.update_layout(
        height=620,
        margin=dict(l=0, r=0, t=40, b=0),
        title="holes, drilling directions and tool path (colour: move time)",
    )
    out.append(pio.to_html(fig, include_plotlyjs=False, full_html=False, div_id="fig-3d"))

    fig = make_subplots(rows=1, cols=2, subplot_titles=("time per move", "cumulative time"))
    for name, moves, c in (("planner's order", res.original_move_s, "#888"),
                           ("optimized", res.optimized_move_s, "#1f77b4")):  # fmt: skip
        fig.add_trace(go.Histogram(x=moves, name=name, opacity=0.6, marker_color=c,
                                   nbinsx=60), row=1, col=1)  # fmt: skip
        fig.add_trace(go.Scatter(y=np.cumsum(moves), name=f"{name} (cumulative)",
                                 line=dict(color=c)), row=1, col=2)  # fmt: skip
    fig.update_layout(barmode="overlay", height=420)
    fig.update_xaxes(title_text="move time [s]", row=1, col=1)
    fig.update_xaxes(title_text="move number", row=1, col=2)
    fig.update_yaxes(title_text="moves", row=1, col=1)
    fig.update_yaxes(title_text="travel [s]", row=1, col=2)
    out.append(pio.to_html(fig, include_plotlyjs=False, full_html=False, div_id="fig-moves"))
    return out


def _slowest(res: OptimizeResult, order, moves, lines, k: int = 10) -> str:
    if moves.size == 0:
        return "<p>no moves</p>"
    rows = []
    walk = list(order) if res.approach is None else ["approach", *order]

    def label(h):
        if h == "approach":
            return "approach"
        return f"hole {h + 1}" + (f" (line {lines[h]})" if lines else "")

    for i in np.argsort(moves)[::-1][:k]:
        rows.append(f"<tr><td>{i + 1}</td><td>{_esc(label(walk[i]))}</td>"
                    f"<td>{_esc(label(walk[i + 1]))}</td><td>{moves[i]:.4f}</td></tr>")  # fmt: skip
    return ("<table><tr><th>move</th><th>from</th><th>to</th><th>time [s]</th></tr>"
            + "".join(rows) + "</table>")  # fmt: skip


def render_report(res: OptimizeResult, job, verify_note: str, summary: dict | None = None) -> str:
    """The report's HTML text; ``summary``: the summary as written (with ``verified`` and
    ``output``), default ``res.summary()``."""
    from plotly.offline import get_plotlyjs

    s = res.summary() if summary is None else summary
    m = res.machine
    lines = job.lines
    png = base64.b64encode(_static_png(res)).decode()
    figs = _figures(res)
    comp = res.comparison
    best = s["optimized_travel_s"]
    method_rows = []
    labels = {
        "planner": "planner's order",
        "zigzag": "zig-zag (section 5.2.1)",
        "nn-distance": "nearest neighbour, eq. (5.2)",
        "chained-2opt": "chained 2-opt (thesis, Table 5.2)",
        "best": f"{s['method']} (the written order)",
        "lower bound": "lower bound (LP / Held–Karp)",
    }
    for key in ("planner", "zigzag", "nn-distance", "chained-2opt", "best", "lower bound"):
        if key not in comp:
            continue
        t = comp[key]
        diff = 100 * (best - t) / t if t > 0 else 0.0
        method_rows.append(f"<tr><td>{_esc(labels[key])}</td><td>{t:.2f}</td>"
                           f"<td>{diff:+.1f} %</td></tr>")  # fmt: skip
    limits = "".join(
        f"<tr><td>{a}</td><td>{m.axes[a].min:g} … {m.axes[a].max:g}</td>"
        f"<td>{m.axes[a].max_velocity:g}</td><td>{m.axes[a].max_acceleration:g}</td>"
        f"<td>{m.axes[a].max_jerk:g}</td><td>{'yes' if m.axes[a].modulo else ''}</td></tr>"
        for a in m.axis_names
    )
    numbers = [
        ("holes / groups", f"{s['holes']} / {s['groups']}"),
        ("travel, planner's order", f"{s['original_travel_s']:.2f} s"),
        ("travel, optimized", f"{s['optimized_travel_s']:.2f} s"),
        ("reduction", f"{s['reduction_pct']:.1f} %"),
        ("lower bound (no order is faster)", f"{s['lower_bound_s']:.2f} s"),
        (
            "at most this far from optimal",
            f"{s['gap_pct']:.2f} %" if s["gap_pct"] is not None else "no bound for this timing",
        ),
        *(
            [
                (
                    "rotary solutions",
                    f"chosen with the order: {s['configurations_changed']} of "
                    f"{s['configuration_alternatives']} holes with alternatives at another one "
                    f"(marked in the 3-D view); {s['program_configurations_travel_s']:.2f} s with "
                    "the programmed ones",
                )
            ]
            if s.get("configurations") == "choose"
            and s.get("program_configurations_travel_s") is not None
            else []
        ),
        ("firing (dwell)", f"{s['firing_time_s']:.2f} s"),
        ("cycle, planner's order", _secs(s["original_cycle_s"])),
        ("cycle, optimized", _secs(s["optimized_cycle_s"])),
    ]
    if s.get("time_optimal_travel_s") is not None:
        numbers.append(
            (
                "time-optimal trajectory (s4) on the optimized order",
                f"{s['time_optimal_travel_s']:.2f} s travel: −{s['time_optimal_pct']:.1f} %",
            )
        )
    num_html = "".join(f"<tr><td>{_esc(a)}</td><td><b>{_esc(b)}</b></td></tr>" for a, b in numbers)
    name = _esc(Path(str(job.path)).name)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>holeseq report: {name}</title>
<script type="text/javascript">{get_plotlyjs()}</script>
<style>
body {{ font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1300px; color: #222; }}
table {{ border-collapse: collapse; margin: 0.5em 0 1.5em; }}
td, th {{ border: 1px solid #ccc; padding: 4px 10px; text-align: right; }}
td:first-child, th:first-child {{ text-align: left; }}
.big {{ font-size: 2.2em; color: #1f77b4; margin: 0.2em 0; }}
.ok {{ color: #2a7d2a; font-weight: bold; }}
img {{ max-width: 100%; border: 1px solid #ddd; }}
</style></head><body>
<h1>holeseq report: {name}</h1>
<p class="big">{s["reduction_pct"]:.1f} % less travel time
({s["original_travel_s"]:.1f} s → {s["optimized_travel_s"]:.1f} s),
cycle {_secs(s["original_cycle_s"])} → {_secs(s["optimized_cycle_s"])}</p>
<p>Written: <code>{_esc(s["output"])}</code> —
<span class="ok">{_esc(verify_note)}</span></p>
<h2>Numbers</h2><table>{num_html}</table>
<h2>Tool path before and after</h2>
{figs[0]}
<p>The same, as a picture:</p>
<img id="static-png" alt="tool paths before and after" src="data:image/png;base64,{png}">
<h2>Moves</h2>
{figs[1]}
<h3>Slowest moves, optimized</h3>
{_slowest(res, res.order, res.optimized_move_s, lines)}
<h3>Slowest moves, planner's order</h3>
{_slowest(res, res.original_order, res.original_move_s, lines)}
<h2>Methods on this part</h2>
<table><tr><th>method</th><th>travel [s]</th><th>written order vs this, eq. (5.3)</th></tr>
{"".join(method_rows)}</table>
<h2>Machine, timing and assumptions</h2>
<p>Machine <b>{_esc(m.name)}</b> ({_esc(m.kinematics)}, {_esc(_chain_text(m))}).
Timing: {_timing_text(s)}.</p>
<table><tr><th>axis</th><th>travel</th><th>max velocity</th><th>max acceleration</th>
<th>max jerk</th><th>modulo</th></tr>{limits}</table>
<ul>
<li>Travel is the sum of the hole-to-hole moves (and the approach from the header's last
positioning, when <code>--start program</code>), each timed rest to rest under every axis'
velocity, acceleration and jerk limit; moves between groups run from one group's last hole to
the next one's first (the retract between them is not timed).</li>
<li>Cycle = travel + firing, where firing is the sum of the programmed dwells (G4 F).</li>
<li>The lower bound is a cutting-plane LP bound (subtour, blossom and comb inequalities; the
Held–Karp 1-tree bound above 6000 holes) of the groups sequenced jointly, one after another (a
run of groups after another: of a path from any of its holes); with rotary solutions chosen,
over every order and every solution; no order of the holes within their groups is faster.</li>
<li>Holes are re-ordered only within their groups; header, separators and footer stay.</li>
<li>"Time-optimal trajectory" (when asked for) re-times the written order's moves along the
same paths with strategy s4, the fastest law under the same limits (linear programs,
<code>holeseq.motion.topp</code>): what a time-optimal controller would save beyond the
controller modelled above; the order was not searched for it.</li>
</ul>
<p style="color:#888">holeseq — search {s["solve_s"]:.1f} s, timing {s["matrix_s"]:.1f} s,
total {s["elapsed_s"] or 0:.1f} s.</p>
</body></html>
"""


def write_report(path: str | Path, res: OptimizeResult, job, verify_note: str) -> None:

    atomic_write(path, render_report(res, job, verify_note))
