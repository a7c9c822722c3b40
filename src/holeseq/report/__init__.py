"""Stage 7, the report: the HTML report of an optimization (`render_report`) and the plot of
one move (`plot_move`).

Imports only from the stages before it and the foundation modules.
"""

from __future__ import annotations

from holeseq.report.html import render_report, write_report
from holeseq.report.plot import plot_move

__all__ = ["plot_move", "render_report", "write_report"]
