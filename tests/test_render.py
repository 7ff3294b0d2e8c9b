"""Rendering: a failed action is drawn red (and named in the text), a moving robot stays on the
map between its two places, and render_mode="human" works headless (the text and a one-time
warning, never an exception), so that PettingZoo's render_test passes."""

import warnings

import numpy as np
import pytest

from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE
from planexec_env.envs import make_dispatch_env
from planexec_env.envs import render as render_module
from planexec_env.envs.render import robot_positions

RED = (214, 39, 40)        # matplotlib's tab:red, the Gantt chart's failed bars
PURPLE = (148, 103, 189)   # tab:purple, a moving robot
#: the frame's columns left of this share are the map, right of it the Gantt chart
MAP_SHARE = 0.38


def pixels(frame: np.ndarray, colour, part: str) -> int:
    """How many pixels of ``colour`` (within 8 per channel) the map or the Gantt panel has."""
    split = int(frame.shape[1] * MAP_SHARE)
    panel = frame[:, :split] if part == "map" else frame[:, split:]
    return int((np.abs(panel.astype(int) - colour).max(axis=2) <= 8).sum())


def node_of(env, text: str) -> int:
    g = env.executor.graph
    return next(n for n in range(1, g.num_nodes) if text in g.node_name(n))


def frames(env):
    """The ansi text and the rgb frame of the current state."""
    from planexec_env.envs.render import render_ansi, render_rgb

    return render_ansi(env), render_rgb(env)


@pytest.fixture
def always_failing(tmp_path):
    """A world in which every goto_waypoint fails, nothing else does, durations nominal."""
    path = tmp_path / "fail.toml"
    path.write_text('[defaults]\nfailure_probability = 0.0\nduration = { kind = "fixed" }\n\n'
                    '[actions.goto_waypoint]\nfailure_probability = 1.0\n')
    return str(path)


def test_a_failed_action_is_drawn_red_and_named(always_failing):
    env = make_dispatch_env(DOMAIN_FILE, RUNNING_EXAMPLE, stochastic=always_failing,
                            render_mode="rgb_array")
    env.reset(seed=0)
    text, frame = frames(env)
    assert "failed" not in text and pixels(frame, RED, "gantt") == 0
    node = node_of(env, "(goto_waypoint r1 wp0 m0)@start")
    env.step(node)
    while env.executor.failed_attempts[node] == 0:
        env.step(env.WAIT)
    text, frame = frames(env)
    line = next(x for x in text.splitlines() if "(goto_waypoint r1 wp0 m0)" in x)
    assert "failed 1x" in line
    assert [x for x in text.splitlines() if "failed" in x and "planned" in x] == [line]
    assert pixels(frame, RED, "gantt") > 50


def test_a_moving_robot_stays_on_the_map():
    env = make_dispatch_env(DOMAIN_FILE, RUNNING_EXAMPLE, stochastic=None,
                            render_mode="rgb_array")
    env.reset(seed=0)
    assert robot_positions(env) == {"r0": ("wp1",), "r1": ("wp0",)}
    text, frame = frames(env)
    assert "moving" not in text and pixels(frame, PURPLE, "map") == 0
    env.step(node_of(env, "(goto_waypoint r0 wp1 m0)@start"))
    env.step(node_of(env, "(goto_waypoint r1 wp0 m0)@start"))
    at = robot_positions(env)
    assert at == {"r0": ("wp1", "m0", 0.0), "r1": ("wp0", "m0", 0.0)}
    text, frame = frames(env)
    assert "robots: r0 moving wp1 -> m0 (0%); r1 moving wp0 -> m0 (0%)" in text
    assert pixels(frame, PURPLE, "map") > 50
    while len([w for w in robot_positions(env).values() if len(w) == 3]) == 2:
        env.step(env.WAIT)  # to the shorter move's end: the other robot is on its way
    at = robot_positions(env)
    arrived = [r for r, where in at.items() if where == ("m0",)]
    moving = [where for where in at.values() if len(where) == 3]
    assert len(arrived) == 1 and len(moving) == 1 and 0 < moving[0][2] < 1
    assert pixels(frames(env)[1], PURPLE, "map") > 50


@pytest.fixture
def headless(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)


def test_human_mode_without_a_display_prints_the_text_after_one_warning(headless, capsys):
    env = make_dispatch_env(DOMAIN_FILE, RUNNING_EXAMPLE, stochastic=None, render_mode="human")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env.reset(seed=0)
        env.step(env.WAIT)
        assert env.render() is None
    notes = [w for w in caught if "render_mode='human'" in str(w.message)]
    assert len(notes) == 1 and "no display" in str(notes[0].message)
    out = capsys.readouterr().out
    assert out.count("task running_example") == 3  # reset, step, render
    env.close()


def test_human_mode_draws_into_its_window_where_a_display_exists(monkeypatch, capsys):
    monkeypatch.setattr(render_module, "display_available", lambda: True)
    import matplotlib.pyplot as plt

    monkeypatch.setattr(plt, "pause", lambda seconds: None)  # the Agg backend shows nothing
    env = make_dispatch_env(DOMAIN_FILE, RUNNING_EXAMPLE, stochastic=None, render_mode="human")
    env.reset(seed=0)
    window = env._window
    assert window.text is False and len(window.figure.axes) == 2
    assert capsys.readouterr().out == ""
    env.close()
    assert env._window is None


def test_a_window_that_fails_to_open_falls_back_to_the_text(monkeypatch, capsys):
    monkeypatch.setattr(render_module, "display_available", lambda: True)
    import matplotlib.pyplot as plt

    def broken(*args, **kwargs):
        raise RuntimeError("no screen")

    monkeypatch.setattr(plt, "figure", broken)
    env = make_dispatch_env(DOMAIN_FILE, RUNNING_EXAMPLE, stochastic=None, render_mode="human")
    with pytest.warns(UserWarning, match="failed to open .*no screen"):
        env.reset(seed=0)
    env.step(env.WAIT)
    assert capsys.readouterr().out.count("task running_example") == 2


def test_pettingzoo_render_test_passes_headless(headless):
    from pettingzoo.test import render_test

    from planexec_env.envs.parallel import DispatchParallelEnv, env

    assert "human" in DispatchParallelEnv.metadata["render_modes"]
    render_test(lambda render_mode=None: env(task="delivery_00", stochastic=None,
                                             render_mode=render_mode))
