"""Validation of the timing models against a measured trace (thesis section 4.5, Table 4.2).

`validate` splits the trace into rest-to-rest moves (`holeseq.validation.trace.split_moves`), takes
each move's rest positions as its two holes, and times it with every model asked for. The
error of a model on a move is ``model - measured`` [s]. Where the trace is noisy a move is
seen to start only once its displacement exceeds the noise threshold, and to end once it
is within it: each model's move is then timed by the same rule (its own trajectory
crossing the same thresholds), so that models and measurement are compared alike.

Moves whose measured profile reaches no limit (no axis above ``MATURED`` of its velocity or
acceleration limit: the thesis' "matured early" moves, which no limit-based model can
time) are flagged in the result, not dropped.
"""

from __future__ import annotations

import base64
import io
from dataclasses import dataclass, field
from html import escape

import numpy as np

from holeseq.costs.retime import move_times
from holeseq.machine.model import Machine
from holeseq.motion.trajectory import move_plan
from holeseq.validation.trace import Move, Trace, split_moves
from holeseq.validation.trace import peaks as trace_peaks

__all__ = ["MATURED", "Validation", "default_models", "validate"]

MATURED = 0.9
GROUP_SHARE = 0.1  # the slowest / median / fastest groups of Table 4.2: a tenth of the moves each


@dataclass
class Validation:
    """The result of `validate`.

    ``measured (n,)`` [s]; ``model[name] (n,)`` [s] each model's time of the moves (timed
    like the measurement, see the module); ``error[name] = model - measured``;
    ``matured (n,)`` bool, moves that reached no limit; ``moves``: the split trace.
    """

    moves: list[Move]
    measured: np.ndarray
    model: dict[str, np.ndarray]
    matured: np.ndarray
    period: float
    noise_corrected: bool
    labels: dict[str, str] = field(default_factory=dict)

    @property
    def error(self) -> dict[str, np.ndarray]:
        return {k: v - self.measured for k, v in self.model.items()}

    def groups(self) -> dict[str, np.ndarray]:
        """Indices of the slowest, median and fastest tenth of the moves (measured)."""
        n = self.measured.size
        k = max(1, round(GROUP_SHARE * n))
        order = np.argsort(self.measured)
        mid = max(0, n // 2 - k // 2)
        return {
            "all": np.arange(n),
            "slowest": order[n - k :],
            "median": order[mid : mid + k],
            "fastest": order[:k],
        }

    def table(self) -> dict[str, dict[str, dict[str, float]]]:
        """Table 4.2: per model and group, mean and standard deviation of the error [ms] and
        the mean relative error [%]."""
        out: dict = {}
        for name, e in self.error.items():
            row = {}
            for g, idx in self.groups().items():
                x = e[idx]
                rel = x / np.maximum(self.measured[idx], 1e-12)
                row[g] = {
                    "mean_ms": 1e3 * float(np.mean(x)),
                    "std_ms": 1e3 * float(np.std(x)),
                    "mean_abs_ms": 1e3 * float(np.mean(np.abs(x))),
                    "mean_rel_pct": 100.0 * float(np.mean(rel)),
                    "moves": int(idx.size),
                }
            out[name] = row
        return out

    def worst(self, name: str, count: int = 10) -> list[dict]:
        """The ``count`` moves ``name`` fits worst."""
        e = self.error[name]
        out = []
        for i in np.argsort(-np.abs(e))[:count]:
            m = self.moves[i]
            out.append({
                "move": int(i) + 1,
                "t_start_s": m.t0,
                "measured_s": float(self.measured[i]),
                "model_s": float(self.model[name][i]),
                "error_ms": 1e3 * float(e[i]),
                "matured_early": bool(self.matured[i]),
            })  # fmt: skip
        return out

    def summary(self) -> dict:
        """JSON-ready: counts, Table 4.2, worst moves per model, the flagged moves."""
        return {
            "moves": len(self.moves),
            "sampling_period_s": self.period,
            "noise_corrected": self.noise_corrected,
            "matured_early": [int(i) + 1 for i in np.flatnonzero(self.matured)],
            "models": self.labels,
            "table": self.table(),
            "worst": {k: self.worst(k, 5) for k in self.model},
        }


def default_models(
    machine: Machine, path: str = "tcp-great-circle", linuxcnc: bool | None = None
) -> dict[str, dict]:
    """The models `validate` compares by default: s1-s4 on ``path``, and LinuxCNC's G0 with
    G61 and G64 (``linuxcnc``; default: when the machine has LinuxCNC's world limits)."""
    out = {s: {"strategy": s, "path": path} for s in ("s1", "s2", "s3", "s4")}
    if linuxcnc or (linuxcnc is None and "world" in machine.controller):
        for b in ("G61", "G64"):
            out[f"linuxcnc-{b}"] = {"strategy": "linuxcnc", "path": "tcp-axes-linear", "blend": b}
    return out


def validate(
    machine: Machine,
    trace: Trace,
    models: dict[str, dict] | None = None,
    *,
    moves: list[Move] | None = None,
    noise: np.ndarray | None = None,
) -> Validation:
    """Time every move of ``trace`` with every model (`default_models` unless given: name ->
    ``{"strategy": ..., "path": ..., **options}``) and compare (see the module)."""
    models = default_models(machine) if models is None else models
    mv = split_moves(trace, noise=noise) if moves is None else moves
    n = len(mv)
    q0 = np.array([m.q0 for m in mv]).reshape(n, 5)
    q1 = np.array([m.q1 for m in mv]).reshape(n, 5)
    p0, p1 = machine.to_workpiece(q0), machine.to_workpiece(q1)
    measured = np.array([m.duration for m in mv])
    lim = np.vstack([machine.max_velocity, machine.max_acceleration])
    peaks = np.array([np.maximum(m.peak_velocity / lim[0], m.peak_acceleration / lim[1]).max()
                      for m in mv]) if n else np.zeros(0)  # fmt: skip
    if "world" in machine.controller and n:
        # LinuxCNC's planner keeps the limits of the programmed (world) coordinates: the
        # workpiece x y z b c of the trace, not its joints
        w = np.asarray(machine.controller["world"])
        wp = np.empty(n)
        for i, m in enumerate(mv):
            s = m.samples
            p = machine.to_workpiece(trace.q[s])
            p[:, 3:] = np.rad2deg(np.unwrap(np.deg2rad(p[:, 3:]), axis=0))
            pv, pa = trace_peaks(trace.t[s], p)
            wp[i] = max((pv / w[0]).max(), (pa / w[1]).max())
        peaks = np.maximum(peaks, wp)
    matured = peaks < MATURED
    scale = np.maximum(np.ptp(trace.q, axis=0), 1.0)
    tol = mv[0].tol if n else np.zeros(5)
    corrected = bool(n) and bool(np.any(tol > 1e-9 * scale))
    out: dict[str, np.ndarray] = {}
    labels = {}
    for name, spec in models.items():
        spec = dict(spec)
        strategy, path = spec.pop("strategy"), spec.pop("path", "tcp-great-circle")
        labels[name] = f"{strategy} on {path}" + "".join(f", {k}={v}" for k, v in spec.items())
        out[name] = _model_times(
            machine, p0, p1, q0, strategy, path, spec, tol if corrected else None
        )
    return Validation(mv, measured, out, matured, trace.period, corrected, labels)


def _model_times(machine, p0, p1, q0, strategy, path, options, tol) -> np.ndarray:
    """Each move's time by the model; with ``tol`` (5,), from its trajectory leaving ``tol``
    of the start to it arriving within ``tol`` of the goal."""

    n = p0.shape[0]
    if tol is None and not options:
        nodes = np.vstack([p0, p1])
        return move_times(
            machine, nodes, np.arange(n), n + np.arange(n), strategy, path, quiet=True
        )
    out = np.empty(n)
    for k in range(n):
        pl = move_plan(machine, p0[k], p1[k], strategy, path, **options)
        out[k] = pl.duration if tol is None else _detected(pl, tol)
    return out


def _detected(pl, tol: np.ndarray, coarse: int = 48, iters: int = 30) -> float:
    """Duration of plan ``pl`` as a trace with thresholds ``tol`` sees it."""
    T = pl.duration
    if T == 0.0:
        return 0.0
    ends = pl.sample(np.array([0.0, T]))[1]

    def dist(t, end):
        q = pl.sample(np.atleast_1d(t))[1]
        return np.max(np.abs(q - ends[end]) / tol, axis=1)

    # leaving: the first instant beyond tol of the start; arriving: the last one beyond tol
    # of the goal (a coarse scan, then bisection on the step where the test flips)
    ts = np.linspace(0.0, T, coarse)
    d = dist(ts, 0)
    k = int(np.argmax(d > 1.0)) if np.any(d > 1.0) else coarse - 1
    t_leave = _flip(lambda t: dist(t, 0)[0] > 1.0, ts[max(k - 1, 0)], ts[k], iters)[1]
    far = np.flatnonzero(dist(ts, 1) > 1.0)
    k = int(far[-1]) if far.size else 0
    t_arrive = _flip(lambda t: dist(t, 1)[0] > 1.0, ts[k], ts[min(k + 1, coarse - 1)], iters)[0]
    return max(t_arrive - t_leave, 0.0)


def _flip(test, lo: float, hi: float, iters: int) -> tuple[float, float]:
    """Narrow ``[lo, hi]``, where ``test`` differs at the two ends, by bisection."""
    at_lo = test(lo)
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if test(mid) == at_lo:
            lo = mid
        else:
            hi = mid
    return lo, hi


def density_png(v: Validation, width: float = 8.0) -> bytes:
    """Figures 4.12 / 4.18: the density of every model's error [ms], as PNG bytes."""

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy.stats import gaussian_kde

    fig, ax = plt.subplots(figsize=(width, 4.0), dpi=110)
    errs = {k: 1e3 * e for k, e in v.error.items()}
    span = np.concatenate(list(errs.values())) if errs else np.zeros(1)
    lo, hi = np.percentile(span, [1, 99]) if span.size else (-1, 1)
    pad = 0.1 * (hi - lo + 1e-9)
    x = np.linspace(lo - pad, hi + pad, 400)
    for name, e in errs.items():
        if e.size > 1 and np.ptp(e) > 0:
            ax.plot(x, gaussian_kde(e)(x), label=f"{name} ({np.mean(e):+.1f} ± {np.std(e):.1f} ms)")
        elif e.size:
            ax.axvline(e[0], label=f"{name} ({e[0]:+.1f} ms)")
    ax.axvline(0.0, color="k", lw=0.6)
    ax.set_xlabel("model − measured [ms]")
    ax.set_ylabel("density")
    ax.set_title(f"timing error over {len(v.moves)} moves")
    ax.legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


def report_html(v: Validation, machine: Machine, source: str) -> str:
    """A self-contained HTML page: Table 4.2, the density plot, the worst moves, the flags."""

    png = base64.b64encode(density_png(v)).decode()
    tab = v.table()
    rows = []
    for name, r in tab.items():
        cells = "".join(f"<td>{r[g]['mean_ms']:+.2f} ± {r[g]['std_ms']:.2f}</td>"
                        for g in ("all", "slowest", "median", "fastest"))  # fmt: skip
        rows.append(f"<tr><td>{escape(name)}</td><td>{escape(v.labels[name])}</td>{cells}</tr>")
    worst = []
    for name in v.model:
        for w in v.worst(name, 5):
            flag = " (matured early)" if w["matured_early"] else ""
            worst.append(f"<tr><td>{escape(name)}</td><td>{w['move']}</td><td>{w['t_start_s']:.3f}</td>"
                         f"<td>{w['measured_s'] * 1e3:.1f}</td><td>{w['model_s'] * 1e3:.1f}</td>"
                         f"<td>{w['error_ms']:+.1f}{flag}</td></tr>")  # fmt: skip
    flagged = ", ".join(str(i + 1) for i in np.flatnonzero(v.matured)) or "none"
    g = {k: i.size for k, i in v.groups().items()}
    seen = ", each model timed as the noisy trace sees it" if v.noise_corrected else ""
    return f"""<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">
<title>holeseq validate: {escape(source)}</title>
<style>body{{font-family:system-ui,sans-serif;margin:2em auto;max-width:1100px}}
table{{border-collapse:collapse;margin:.5em 0 1.5em}}td,th{{border:1px solid #ccc;padding:3px 9px;
text-align:right}}td:first-child,th:first-child,td:nth-child(2){{text-align:left}}</style></head><body>
<h1>Timing models against {escape(source)}</h1>
<p>{len(v.moves)} rest-to-rest moves, sampled every {v.period * 1e3:.2f} ms; machine
<b>{escape(machine.name)}</b>. Error = model − measured{seen}.</p>
<h2>Error by model (Table 4.2) [ms, mean ± std]</h2>
<table><tr><th>model</th><th>what</th><th>all ({g["all"]})</th><th>slowest ({g["slowest"]})</th>
<th>median ({g["median"]})</th><th>fastest ({g["fastest"]})</th></tr>{"".join(rows)}</table>
<h2>Density of the error (Figures 4.12, 4.18)</h2>
<img alt="error density" src="data:image/png;base64,{png}">
<h2>Moves that fit worst</h2>
<table><tr><th>model</th><th>move</th><th>start [s]</th><th>measured [ms]</th><th>model [ms]</th>
<th>error [ms]</th></tr>{"".join(worst)}</table>
<h2>Flagged: matured early</h2>
<p>Moves whose measured profile reached no limit (no axis above {MATURED:.0%} of its velocity
or acceleration limit): {flagged}. No limit-based model can time them; they are kept in the
table.</p>
</body></html>
"""
