"""Rendering of the dispatch environments: text status, and a map beside a Gantt chart."""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

import numpy as np

from ..plans.graph import END, START
from ..sim.executor import STATUS_NAMES

if TYPE_CHECKING:
    from matplotlib.backends.backend_agg import FigureCanvasAgg


def render_ansi(env) -> str:
    ex = env.executor
    m = ex.metrics
    lines = [f"task {env.task_name}  t={ex.now:.2f}  replans={m.replans}  "
             f"actions={m.actions_executed}  failures={m.failures}  "
             f"{'GOAL' if ex.done else ''} triggers={sorted(ex.triggers)}"]
    mask = ex.mask()
    for n in range(1, ex.graph.num_nodes):
        if ex.graph.kinds[n] == END:
            continue
        status = STATUS_NAMES[ex.status[n]]
        mark = "*" if mask[n] else " "
        t = ex.graph.times[n] + ex.offset
        lines.append(f" {mark}{n:4d} {status:9s} planned {t:8.2f}  {ex.graph.node_name(n)}")
    return "\n".join(lines) + "\n"


def layout_positions(task):
    """2-D positions of the waypoints by classical MDS of the distance table."""
    places = [o for o, t in task.objects.items() if t in ("waypoint", "machine")]
    if not places:
        return {}
    dist = {f: v for f, v in zip(task.static_fluents, task.static_values)}
    n = len(places)
    d = np.zeros((n, n))
    for i, a in enumerate(places):
        for j, b in enumerate(places):
            if i != j:
                d[i, j] = dist.get(f"(distance {a} {b})", np.nan)
    d = np.nan_to_num(d, nan=np.nanmax(d) if np.isfinite(d).any() else 1.0)
    j = np.eye(n) - np.ones((n, n)) / n
    b = -0.5 * j @ (d ** 2) @ j
    w, v = np.linalg.eigh(b)
    order = np.argsort(w)[::-1][:2]
    xy = v[:, order] * np.sqrt(np.maximum(w[order], 0))
    return {p: (float(x), float(y)) for p, (x, y) in zip(places, xy)}


def render_rgb(env) -> np.ndarray:
    import matplotlib  # loads on the first rgb_array frame: import planexec_env never needs it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ex = env.executor
    task = env.task
    fig, (ax_map, ax_gantt) = plt.subplots(1, 2, figsize=(11, 4.5),
                                          gridspec_kw={"width_ratios": [1, 1.6]})
    pos = layout_positions(task)
    props = ex.world.props
    for place, (x, y) in pos.items():
        machine = task.objects[place] == "machine"
        on = task.prop_index.get(f"(machine_on {place})")
        colour = "tab:green" if on is not None and props >> on & 1 else (
            "tab:red" if machine else "tab:blue")
        ax_map.scatter([x], [y], marker="s" if machine else "o", s=90, c=colour)
        ax_map.annotate(place, (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7)
    for r in task.objects_of_type(getattr(env, "owner_type", "robot")):
        for place, (x, y) in pos.items():
            i = task.prop_index.get(f"(robot_at {r} {place})")
            if i is not None and props >> i & 1:
                ax_map.scatter([x], [y], marker="^", s=60, c="k")
                ax_map.annotate(r, (x, y), textcoords="offset points", xytext=(-10, -12),
                                fontsize=7)
    ax_map.set_title(f"{env.task_name}  t={ex.now:.1f}")
    ax_map.set_xticks([])
    ax_map.set_yticks([])
    g = ex.graph
    rows = [n for n in range(1, g.num_nodes) if g.kinds[n] != END]
    colours = {0: "lightgrey", 1: "tab:orange", 2: "tab:green", 3: "tab:red"}
    for row, n in enumerate(rows):
        start = ex.executed.get(n, g.times[n]) + ex.offset
        end_node = g.partner[n]
        if g.kinds[n] == START:
            end = ex.executed.get(int(end_node), g.times[end_node]) + ex.offset
        else:
            end = start + 0.5
        if ex.status[n] == 1:
            end = max(end, ex.now)
        ax_gantt.barh(row, max(end - start, 0.5), left=start, color=colours[int(ex.status[n])])
    ax_gantt.axvline(ex.now, color="k", lw=1)
    ax_gantt.set_yticks(range(len(rows)))
    ax_gantt.set_yticklabels([g.node_name(n).replace("@start", "")[:32] for n in rows],
                             fontsize=6)
    ax_gantt.invert_yaxis()
    ax_gantt.set_xlabel("time")
    ax_gantt.set_title("plan: done (green), executing (orange), pending (grey), failed (red)",
                       fontsize=8)
    fig.tight_layout()
    fig.canvas.draw()
    canvas = cast("FigureCanvasAgg", fig.canvas)  # the Agg backend chosen above
    image = np.asarray(canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return image
