"""Frames per second of headless (rgb_array) rendering: hcs_gym's driver view against highway-env's.

In one run, on the same machine:

* ``Renderer.draw`` at 960 x 540 driving along a seeded random road (``hcs_gym.road.random_road``)
  at 25 m/s, one frame every 20 ms of road (the car's pose moves along the median);
* ``HCSDriving-v0`` with ``render_mode="rgb_array"``: ``env.render()`` between random-action steps;
* the peer, highway-env ``racetrack-v1`` (600 x 600, its default): ``env.render()`` between steps.

Only the render calls are timed (steps are not). The cases run in turn, ``--repeats`` rounds, and
each figure is its best round, so other work on the machine biases the ratios less. The ratio column
is frames/s over the peer's; megapixels/s puts the different frame sizes on one scale. This prints a
table; it is not a test.

    python benchmarks/render_speed.py [--frames 300] [--repeats 3]
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import gymnasium as gym
import numpy as np

import hcs_gym
from hcs_gym.render import Renderer
from hcs_gym.reporting import machine_line, markdown_table, script_parser
from hcs_gym.road import random_road

SPEED_MPS = 25.0
DT_S = 0.02


@dataclass
class Case:
    """One renderer under test: a timed ``render_once`` and an untimed ``between`` (a step)."""

    label: str
    render_once: Callable[[], np.ndarray]
    between: Callable[[], None]
    close: Callable[[], None]
    best_rate: float = 0.0

    def run(self, frames: int) -> None:
        """Time ``frames`` render calls; keep the best frames/s seen."""
        spent = 0.0
        for _ in range(frames):
            self.between()
            start = time.perf_counter()
            frame = self.render_once()
            spent += time.perf_counter() - start
            assert frame is not None and frame.dtype == np.uint8
        self.best_rate = max(self.best_rate, frames / spent)

    @property
    def size(self) -> tuple[int, int]:
        height, width, _ = self.render_once().shape
        return width, height


def renderer_case() -> Case:
    """Renderer.draw along a random road at SPEED_MPS, the HUD showing two caller lines."""
    road = random_road(0)
    renderer = Renderer("rgb_array")
    renderer.set_road(road.median_xy(spacing_m=1.0), road.width_m)
    state = {"s": 0.0}

    def advance() -> None:
        state["s"] = (state["s"] + SPEED_MPS * DT_S) % road.length_m

    def render_once() -> np.ndarray:
        x, y = road.point_at(state["s"])
        pose = (x, y, float(road.heading_at(state["s"])))
        return renderer.draw(pose, SPEED_MPS, 0.01, 800.0, ("REC ●", f"t = {state['s'] / SPEED_MPS:.2f} s"))

    return Case("hcs_gym Renderer.draw", render_once, advance, renderer.close)


def env_case(env_id: str, label: str) -> Case:
    """env.render() of a Gymnasium env, a random-action step (and reset at episode ends) between frames."""
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    env.action_space.seed(0)

    def step() -> None:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()

    return Case(label, env.render, step, env.close)


def main() -> None:
    parser = script_parser(__doc__)
    parser.add_argument("--frames", type=int, default=300, help="timed frames per run")
    parser.add_argument("--repeats", type=int, default=3, help="runs per case; the best is reported")
    args = parser.parse_args()
    import highway_env  # noqa: F401  (registers racetrack-v1)

    warnings.filterwarnings("ignore", module="highway_env")
    cases = [
        renderer_case(),
        env_case("HCSDriving-v0", "HCSDriving-v0 env.render()"),
        env_case("racetrack-v1", "highway-env racetrack-v1 env.render() (peer)"),
    ]
    for _ in range(args.repeats):  # round robin, so a burst of other work hits every case alike
        for case in cases:
            case.run(args.frames)
    peer_rate = cases[-1].best_rate
    print(
        f"hcs_gym {hcs_gym.__version__}; best of {args.repeats} runs of {args.frames} frames, "
        f"cases taken in turn\n{machine_line()}"
    )
    rows = []
    for case in cases:
        (width, height), rate = case.size, case.best_rate
        megapixels = rate * width * height / 1e6
        rows.append(
            [case.label, f"{width}x{height}", f"{rate:.0f}", f"{megapixels:.1f}", f"{rate / peer_rate:.2f}"]
        )
        case.close()
    print(markdown_table(rows, ["renderer", "frame", "frames/s", "Mpx/s", "vs peer"], align="lrrrr"))


if __name__ == "__main__":
    main()
