"""The article's thesis at full budget: are the HCS models closer to their humans than RL and BC baselines?

Runs ``hcs-gym compare --budget full`` (:func:`agents.compare.compare`): each scripted preset (the
"humans"), its HCS model and its BC model (both by the per-preset recipe, on the same shipped
demonstrations, the BC MLP sized after the cascade network by eq. (1)), and PPO and SAC at the RL
benchmark's budgets, one row per seed; criteria on ``--roads`` unseen 2 km roads; sigma of every
policy, driven on the held-out recordings' roads, to every human's recordings (one codebook for all,
as in the similarity study). Models are cached under ``--out`` (a second run
only scores). Prints the table, then per driver the verdict - the HCS models' sigma to their own
human against the best RL or BC baseline's - and the count of drivers for which it holds, with the
wall time and the load average before and after (other jobs may share the cores).

    .venv/bin/python experiments/compare_baselines.py [--presets stan oliver] [--seeds 0 1 2] [--roads 20]
                                                     [--out runs/compare]
"""

from __future__ import annotations

import os
import shlex
import sys
import time

from agents.compare import compare
from agents.scripted import PRESETS
from hcs_gym.reporting import (
    add_out_argument,
    add_presets_argument,
    add_roads_arguments,
    machine_line,
    script_parser,
)


def main() -> int:
    parser = script_parser(__doc__)
    add_presets_argument(parser, PRESETS)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    add_roads_arguments(parser)
    add_out_argument(parser, "runs/compare")
    args = parser.parse_args()
    load_before, start = os.getloadavg()[0], time.perf_counter()
    result = compare(
        args.presets,
        budget="full",
        out_dir=args.out,
        n_roads=args.roads,
        road_seed=args.road_seed,
        seeds=args.seeds,
        command=shlex.join([".venv/bin/python", *sys.argv]),
    )
    wall_s = time.perf_counter() - start
    print(result.format())
    holds = [v for v in result.verdicts if v.outcome == "holds for every seed"]
    on_means = [v for v in result.verdicts if v.outcome.startswith("holds on the seed means")]
    print(
        f"\nthesis holds for every seed for {len(holds)} of {len(result.verdicts)} drivers "
        f"({', '.join(v.driver for v in holds) or 'none'}); on the seed means only for {len(on_means)} "
        f"({', '.join(v.driver for v in on_means) or 'none'})"
    )
    print(
        f"wall time {wall_s / 60:.1f} min (cached models are loaded, not retrained); load average "
        f"{load_before:.1f} before, {os.getloadavg()[0]:.1f} after\n{machine_line()}"
    )
    print(f"files → {args.out}: " + ", ".join(path.name for path in result.files))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
