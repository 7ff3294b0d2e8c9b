"""Rendering of the dispatch environments: text status, and a map beside a Gantt chart."""

from __future__ import annotations

from typing import Any, Optional

import numpy as np

from ..plans.graph import END, START
from ..sim.executor import STATUS_NAMES


#: colours of the Gantt chart's bars, by a node's state (see :func:`node_state`)
STATE_COLOURS = {"pending": "lightgrey", "executing": "tab:orange", "done": "tab:green",
                 "failed": "tab:red"}
#: the map's colour of a robot that is moving between two places
MOVING_COLOUR = "tab:purple"


def node_state(ex, n: int) -> str:
    """``pending``, ``executing``, ``done``, or ``failed``: pending again after its action
    failed (a failed action's nodes return to pending and may be retried)."""
    status = STATUS_NAMES[ex.status[n]]
    if status == "pending" and ex.failed_attempts[n] > 0:
        return "failed"
    return status


def render_ansi(env) -> str:
    ex = env.executor
    m = ex.metrics
    lines = [f"task {env.task_name}  t={ex.now:.2f}  replans={m.replans}  "
             f"actions={m.actions_executed}  failures={m.failures}  "
             f"{'GOAL' if ex.done else ''} triggers={sorted(ex.triggers)}"]
    robots = robot_positions(env)
    if robots:
        lines.append("robots: " + "; ".join(
            f"{r} at {where[0]}" if len(where) == 1 else
            f"{r} moving {where[0]} -> {where[1]} ({100 * where[2]:.0f}%)"
            for r, where in robots.items()))
    mask = ex.mask()
    for n in range(1, ex.graph.num_nodes):
        if ex.graph.kinds[n] == END:
            continue
        state = node_state(ex, n)
        if state == "failed":
            state = f"failed {ex.failed_attempts[n]}x"
        mark = "*" if mask[n] else " "
        t = ex.graph.times[n] + ex.offset
        lines.append(f" {mark}{n:4d} {state:9s} planned {t:8.2f}  {ex.graph.node_name(n)}")
    return "\n".join(lines) + "\n"


def robot_positions(env) -> dict:
    """Where each robot (``owner_type`` object) is, in domains with ``(robot_at ?r ?place)``:
    ``{robot: (place,)}`` where it holds, ``{robot: (from, to, progress)}`` while an action of
    the robot with two places in its arguments runs (``goto_waypoint r from to``: ``robot_at``
    is deleted at its start and added at its end), progress in [0, 1] by the clock; robots
    with neither are left out, and so is every robot in domains without ``robot_at``."""
    ex, task = env.executor, env.task
    places = [o for o, t in task.objects.items() if t in ("waypoint", "machine")]
    props = ex.world.props
    out: dict = {}
    for r in task.objects_of_type(getattr(env, "owner_type", "robot")):
        for place in places:
            i = task.prop_index.get(f"(robot_at {r} {place})")
            if i is not None and props >> i & 1:
                out[r] = (place,)
                break
        if r in out:
            continue
        for a, running in sorted(ex.world.running.items()):
            action = task.actions[a]
            ends = [x for x in action.args[1:] if x in places]
            if action.args and action.args[0] == r and len(ends) >= 2:
                span = running.end_time - running.start_time
                progress = 1.0 if span <= 0 else (ex.now - running.start_time) / span
                out[r] = (ends[0], ends[-1], min(max(progress, 0.0), 1.0))
                break
    return out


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
    """The frame as an (H, W, 3) uint8 array: the map left, the plan's Gantt chart right."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.5))
    canvas = FigureCanvasAgg(fig)  # no pyplot, no backend switch: the caller's stays
    draw(env, fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def draw(env, fig) -> None:
    """Draws the frame into the matplotlib Figure ``fig`` (emptied first)."""
    fig.clear()
    ax_map, ax_gantt = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1, 1.6]})
    ex = env.executor
    task = env.task
    pos = layout_positions(task)
    props = ex.world.props
    for place, (x, y) in pos.items():
        machine = task.objects[place] == "machine"
        on = task.prop_index.get(f"(machine_on {place})")
        colour = "tab:green" if on is not None and props >> on & 1 else (
            "tab:red" if machine else "tab:blue")
        ax_map.scatter([x], [y], marker="s" if machine else "o", s=90, c=colour)
        ax_map.annotate(place, (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7)
    for r, where in robot_positions(env).items():
        if len(where) == 1:
            x, y = pos[where[0]]
            ax_map.scatter([x], [y], marker="^", s=60, c="k")
            ax_map.annotate(r, (x, y), textcoords="offset points", xytext=(-10, -12),
                            fontsize=7)
            continue
        (x0, y0), (x1, y1), k = pos[where[0]], pos[where[1]], where[2]
        x, y = x0 + k * (x1 - x0), y0 + k * (y1 - y0)
        ax_map.plot([x0, x1], [y0, y1], ls=":", lw=1, c=MOVING_COLOUR)
        ax_map.scatter([x], [y], marker="^", s=60, c=MOVING_COLOUR)
        ax_map.annotate(f"{r} -> {where[1]}", (x, y), textcoords="offset points",
                        xytext=(-10, -12), fontsize=7, color=MOVING_COLOUR)
    ax_map.set_title(f"{env.task_name}  t={ex.now:.1f}")
    ax_map.set_xticks([])
    ax_map.set_yticks([])
    g = ex.graph
    rows = [n for n in range(1, g.num_nodes) if g.kinds[n] != END]
    for row, n in enumerate(rows):
        start = ex.executed.get(n, g.times[n]) + ex.offset
        end_node = int(g.partner[n])
        if g.kinds[n] == START:  # the actual end, else the nominal duration from the start
            end = ex.executed[end_node] + ex.offset if end_node in ex.executed else \
                start + g.times[end_node] - g.times[n]
        else:
            end = start + 0.5
        if ex.status[n] == 1:
            end = max(end, ex.now)
        ax_gantt.barh(row, max(end - start, 0.5), left=start,
                      color=STATE_COLOURS[node_state(ex, n)])
    ax_gantt.axvline(ex.now, color="k", lw=1)
    ax_gantt.set_yticks(range(len(rows)))
    ax_gantt.set_yticklabels([g.node_name(n).replace("@start", "")[:32] for n in rows],
                             fontsize=6)
    ax_gantt.invert_yaxis()
    ax_gantt.set_xlabel("time")
    ax_gantt.set_title("plan: done (green), executing (orange), pending (grey), failed and "
                       "pending again (red)", fontsize=8)
    fig.tight_layout()


def display_available() -> bool:
    """Whether matplotlib can open a window here: an interactive backend (the one it picks,
    or ``MPLBACKEND``), and on Linux an X or Wayland display."""
    import os
    import sys

    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                 or os.environ.get("WAYLAND_DISPLAY")):
        return False
    import matplotlib

    backend = matplotlib.get_backend().lower()
    try:
        from matplotlib.backends import BackendFilter, backend_registry

        batch = backend_registry.list_builtin(BackendFilter.NON_INTERACTIVE)
    except ImportError:  # matplotlib < 3.9
        from matplotlib import rcsetup

        batch = getattr(rcsetup, "non_interactive_bk", ["agg", "pdf", "ps", "svg"])
    return backend not in {b.lower() for b in batch}


class HumanWindow:
    """``render_mode="human"``: the frame in a matplotlib window where a display exists;
    else (no display, a non-interactive backend, or a window that fails to open) the ansi
    text printed to stdout, after a one-time note (a gymnasium logger warning). It never
    raises."""

    def __init__(self, fps: float = 4.0):
        self.fps = float(fps)
        self.figure: Any = None  # the window's matplotlib Figure
        self.text: Optional[bool] = None  # decided at the first frame

    def show(self, env) -> None:
        if self.text is None:
            self.text = not display_available()
            if self.text:
                self._note("no display (no DISPLAY/WAYLAND_DISPLAY, or a non-interactive "
                           "matplotlib backend)")
        if not self.text:
            try:
                import matplotlib.pyplot as plt

                if self.figure is None or not plt.fignum_exists(self.figure.number):
                    self.figure = plt.figure("planexec", figsize=(11, 4.5))
                draw(env, self.figure)
                self.figure.canvas.draw_idle()
                plt.pause(1.0 / self.fps)
                return
            except Exception as e:  # a window that cannot open: text from now on
                self.text = True
                self._note(f"the window failed to open ({type(e).__name__}: {e})")
        print(render_ansi(env), flush=True)

    def close(self) -> None:
        if self.figure is not None:
            import matplotlib.pyplot as plt

            plt.close(self.figure)
            self.figure = None

    @staticmethod
    def _note(why: str) -> None:
        import gymnasium as gym

        gym.logger.warn(f"render_mode='human': {why}; printing the ansi text to stdout instead "
                        f"(render_mode='rgb_array' gives the frames as arrays)")
