"""HCS models of the scripted presets: training time, open-loop e_RMS beside closed-loop results.

For every preset of :mod:`agents.scripted` (its true delay d known):

1. record perturbed demonstrations on the training roads of the shipped datasets (random roads
   100-102, 2 km, motor-noise seed 1; the pulses of
   :data:`agents.compare.recipes.DEMONSTRATION_PERTURBATION`: the driver's intended command is the
   target, the perturbed applied command an input - the drift remedy of :mod:`agents.imitation.hcs`);
2. train an HCS model, ``InputRepresentation(n_s=2, n_c=2, n_r=15, tau=1, delay=d)``, 10 hidden
   units at most, once per ``--train-seeds`` seed; the fit is timed;
3. open-loop e_RMS on the held-out recordings ``recordings/<preset>-test-v0`` (unperturbed, unseen
   roads 200-202);
4. closed loop with :func:`hcs_gym.evaluation.evaluate` on ``--roads`` unseen generated 2 km roads
   (random roads ``--road-seed`` ...): completion (``road_end``) and mean speed of the completed
   episodes, beside the driver's own (noise seed 3) on the same roads - the peer of every ratio;
5. sigma (eq. 14, :class:`hcs_gym.similarity.StochasticSimilarity` fitted on the held-out test
   recordings) of the model's rollouts on the same three test roads, beside the ceiling: sigma of the
   driver's independent run, ``recordings/<preset>-train-v0``.

With ``--drift`` the same model (first training seed) is also trained on the shipped *unperturbed*
recording ``recordings/<preset>-train-v0`` (no remedy) to show the drift. A bar chart goes to ``--out``.

    .venv/bin/python experiments/hcs_agent.py [--presets stan oliver] [--roads 20] [--train-seeds 0 1 2]
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from agents.compare.recipes import DEMONSTRATION_PERTURBATION, demonstrations, preset_representation
from agents.compare.scoring import comparison_roads
from agents.imitation.hcs import HCSAgent
from agents.scripted import PRESETS, preset
from hcs_gym.recording import DriverInfo, load, record
from hcs_gym.recording.shipped import shipped_dataset
from hcs_gym.reporting import (
    add_out_argument,
    add_presets_argument,
    add_roads_arguments,
    closed_loop,
    machine_line,
    script_parser,
)
from hcs_gym.similarity import StochasticSimilarity

N_EPISODES = 3
"""Perturbed 2 km demonstrations recorded per preset (the recipe's pulses, roads 100-102)."""


def model_sigma(agent: HCSAgent, reference: StochasticSimilarity, directory: Path) -> float:
    """sigma of the model's rollouts on the test roads 200-202 against the fitted reference."""
    path = record(
        agent,
        DriverInfo("model", "model"),
        directory,
        n_episodes=3,
        road_seed=200,
        mode="overwrite",
        progress=False,
    )
    return reference.score(load(path))


def main() -> int:
    parser = script_parser(__doc__)
    add_presets_argument(parser, PRESETS)
    add_roads_arguments(parser)
    parser.add_argument("--train-seeds", type=int, nargs="+", default=[0], help="random_state of training")
    parser.add_argument("--hidden", type=int, default=10)
    parser.add_argument("--drift", action="store_true", help="also train on the unperturbed recordings")
    add_out_argument(parser, "runs/experiments/hcs_agent")
    args = parser.parse_args()
    roads = comparison_roads(args.roads, args.road_seed, 2000.0)
    machine = machine_line()
    header = (
        f"{'preset':<7} {'data':<11} {'seed':>4} {'units':>5} {'fit s':>6} {'e_RMS delta mrad':>16} "
        f"{'e_RMS P_f N':>11} {'completed':>9} {'speed m/s':>9} {'driver m/s':>10} {'speed ratio':>11} "
        f"{'sigma':>6} {'ceiling':>7}  ends"
    )
    lines, bars = [header], []
    with tempfile.TemporaryDirectory() as scratch:
        for name in args.presets:
            test = load(shipped_dataset(name, "test"))
            reference = StochasticSimilarity(random_state=0).fit(test)
            ceiling = reference.score(load(shipped_dataset(name, "train")))
            driver_completion, driver_speed, _ = closed_loop(preset(name, seed=3), roads)
            lines.append(
                f"{name:<7} {'(driver)':<11} {'':>4} {'':>5} {'':>6} {'':>16} {'':>11} "
                f"{driver_completion:>9.0%} {driver_speed:>9.2f} {driver_speed:>10.2f} {1.0:>11.3f} "
                f"{ceiling:>6.3f} {ceiling:>7.3f}"
            )
            sources = {
                "perturbed": demonstrations(
                    name, Path(scratch) / f"{name}-perturbed", N_EPISODES, 2000.0, False
                )
            }
            if args.drift:
                sources["unperturbed"] = shipped_dataset(name, "train")
            for label, source in sources.items():
                for seed in args.train_seeds if label == "perturbed" else args.train_seeds[:1]:
                    agent = HCSAgent(
                        preset_representation(name), max_hidden_units=args.hidden, random_state=seed
                    )
                    start = time.perf_counter()
                    agent.fit(source)
                    fit_s = time.perf_counter() - start
                    rms = agent.open_loop_rms(test)
                    completion, speed, ends = closed_loop(agent, roads)
                    sigma = model_sigma(agent, reference, Path(scratch) / "rollouts")
                    units = agent.regressor_.n_hidden_units_
                    lines.append(
                        f"{name:<7} {label:<11} {seed:>4} {units:>5} {fit_s:>6.1f} "
                        f"{rms[0] * 1e3:>16.2f} {rms[1]:>11.0f} {completion:>9.0%} {speed:>9.2f} "
                        f"{driver_speed:>10.2f} {speed / driver_speed:>11.3f} {sigma:>6.3f} {ceiling:>7.3f}  "
                        f"{ends}"
                    )
                    bars.append((f"{name} {label} {seed}", completion, speed / driver_speed))
                    print(lines[-1], flush=True)
    print()
    print(
        f"HCS models: {args.roads} unseen 2 km roads (seeds {args.road_seed}..), perturbed demonstrations "
        f"{DEMONSTRATION_PERTURBATION}\nat the start: {machine}"
    )
    print("\n".join(lines))
    _plot(bars, args.out)
    return 0


def _plot(bars: list[tuple[str, float, float]], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    labels = [b[0] for b in bars]
    figure, axes = plt.subplots(1, 2, figsize=(11, 0.35 * len(bars) + 1.5), sharey=True)
    axes[0].barh(labels, [b[1] * 100 for b in bars], color="tab:blue")
    axes[0].axvline(90, color="k", ls="--", lw=1)
    axes[0].set_xlabel("unseen roads completed, %")
    axes[1].barh(labels, [b[2] for b in bars], color="tab:orange")
    for x in (0.9, 1.1):
        axes[1].axvline(x, color="k", ls="--", lw=1)
    axes[1].set_xlabel("mean speed / driver's")
    axes[0].invert_yaxis()
    figure.tight_layout()
    figure.savefig(out / "hcs_agent.png", dpi=120)
    plt.close(figure)
    print(f"plot → {out / 'hcs_agent.png'}")


if __name__ == "__main__":
    raise SystemExit(main())
