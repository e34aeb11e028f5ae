"""Ray scaling: the same batch of independent HCS fits on 1 worker and on 2 single-threaded workers.

Workload (what one search iteration of the input selection runs): ``--tasks`` short HCS fits, each
:func:`agents.compare.recipes.preset_agent` of a preset (cycling stan, oliver, nora, tom, tim) with
``--hidden`` hidden units at most, trained on the preset's shipped demonstrations. The batch goes
through :func:`hcs_gym.distributed.run_tasks` twice: on a local Ray instance of 1 CPU (one worker:
the tasks run one after the other) and on one of 2 CPUs (two workers, each pinned to one thread).
Instance start and worker start-up are not timed (both workers import the fitting code first);
every fit is seeded, so both runs must return the same networks (checked).

The machine line gives the load average and the same-run Pendulum-v1 baseline: on a machine whose
cores other work shares, the speed-up measures what Ray gets of those cores.
Usage: ``python benchmarks/ray_scaling.py [--tasks 4] [--hidden 2]``.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from hcs_gym.distributed import ray_session, run_tasks
from hcs_gym.reporting import machine_line, markdown_table, script_parser

PRESET_CYCLE = ("stan", "oliver", "nora", "tom", "tim")
TARGET_SPEEDUP = 1.7


def fit(task: tuple[str, int]) -> tuple[float, float, list[np.ndarray]]:
    """One short HCS fit of ``(preset, hidden units)``: its wall and CPU time in the worker, s, and the
    network's arrays (to check both runs agree)."""
    from agents.compare.recipes import preset_agent, shipped_demonstrations

    name, hidden = task
    wall, cpu = time.perf_counter(), time.process_time()
    agent = preset_agent(name, 0, max_hidden_units=hidden, verbose=False)
    agent.fit(shipped_demonstrations(name))
    _, arrays = agent.regressor_.to_arrays()
    return time.perf_counter() - wall, time.process_time() - cpu, [arrays[k] for k in sorted(arrays)]


def warm_up(_: Any) -> int:
    """Import the fitting code in a worker (held 2 s so that every worker gets one)."""
    import agents.compare.recipes  # noqa: F401

    time.sleep(2.0)
    return 0


def run_batch(workers: int, tasks: list[tuple[str, int]], temp: Path) -> tuple[float, list[Any]]:
    """Wall time (s) of the batch on a local instance of ``workers`` CPUs, and its values."""
    with ray_session(num_cpus=workers, temp_dir=temp):
        run_tasks(warm_up, range(workers))
        start = time.perf_counter()
        outcomes = run_tasks(fit, tasks, retries=0, progress=True, desc=f"{workers} worker(s)")
        wall = time.perf_counter() - start
    failed = [o.error for o in outcomes if not o.ok]
    if failed:
        raise RuntimeError(f"{len(failed)} fits failed: {failed[0]}")
    return wall, [o.value for o in outcomes]


def main() -> None:
    parser = script_parser(__doc__)
    parser.add_argument("--tasks", type=int, default=4, help="HCS fits in the batch (default 4)")
    parser.add_argument("--hidden", type=int, default=2, help="hidden units at most per fit (default 2)")
    args = parser.parse_args()
    tasks = [(PRESET_CYCLE[k % len(PRESET_CYCLE)], args.hidden) for k in range(args.tasks)]
    with tempfile.TemporaryDirectory(prefix="ray-bench-") as temp:
        one_s, one = run_batch(1, tasks, Path(temp))
        two_s, two = run_batch(2, tasks, Path(temp))
    same = all(
        all(np.array_equal(x, y) for x, y in zip(a[2], b[2], strict=True))
        for a, b in zip(one, two, strict=True)
    )
    speedup = one_s / two_s
    rows = [
        [label, f"{wall:.1f}", f"{sum(v[0] for v in values):.1f}", f"{sum(v[1] for v in values):.1f}", ratio]
        for label, wall, values, ratio in (
            ("1 worker", one_s, one, "1.00"),
            ("2 workers", two_s, two, f"{speedup:.2f}"),
        )
    ]
    print(machine_line())
    print(
        f"{args.tasks} HCS fits (preset recipe, at most {args.hidden} hidden units, shipped demonstrations)\n"
    )
    columns = ["Ray workers", "batch wall (s)", "fits' wall (s)", "fits' CPU (s)", "speed-up"]
    print(markdown_table(rows, columns, "lrrrr"))
    verdict = "met" if speedup >= TARGET_SPEEDUP else "NOT met"
    print(f"\nspeed-up {speedup:.2f}x (target >= {TARGET_SPEEDUP}x: {verdict}); same networks: {same}")


if __name__ == "__main__":
    main()
