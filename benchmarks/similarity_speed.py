"""Speed of the similarity measure sigma (hcs_gym.similarity), with hmmlearn measured in the same run.

Workload of the issue: two 20,000-sample, 5-dimensional driving-like trajectories (3 states + 2 on-off
commands; 2,499 symbols each), codebook 128, 8-state HMMs, 3 seeded restarts, tolerance 1e-4 nats
per symbol. Rows:

* sigma between two trajectories: features, LBG codebook, both HMM fits, the four evaluations;
* scoring one rollout against an already fitted reference (features, quantising, one HMM fit);
* one Baum–Welch iteration, ours against hmmlearn's CategoricalHMM (``implementation="scaling"`` and
  the default ``"log"``) from the same starting model for the same number of iterations, with the
  final log-likelihoods side by side;
* the reference HMM fit (3 restarts, same starts; our stopping rule, and hmmlearn for exactly as many
  iterations) by both libraries.

Numba compilation is excluded (one warm-up call). Times are the median of ``--repeats`` runs; the
machine is shared, so the machine line (load average, a same-run Pendulum-v1 baseline) is printed
and ratios are the figure that travels.

    .venv/bin/python benchmarks/similarity_speed.py [--repeats 7] [--json runs/benchmarks/similarity.json]
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from hmmlearn.hmm import CategoricalHMM

from hcs_gym.reporting import machine_line, pendulum_steps_per_s, script_parser
from hcs_gym.similarity import HMMSettings, StochasticSimilarity, Symboliser
from hcs_gym.similarity.hmm import DEFAULT_RESTARTS, DEFAULT_TOL, baum_welch, random_start
from hcs_gym.similarity.synthetic import AGGRESSIVE, CALM, DrivingStyle, synthetic_trajectory
from hcs_gym.similarity.threads import single_blas_thread

N_SAMPLES = 20_000
EM_ITERATIONS = 50
TARGET_SIGMA_S = 0.25
TARGET_SCORE_S = 0.1
SIGMA_NORMALISED_TARGET = 25_000
"""sigma of the 20,000-sample pair in seconds x Pendulum-v1 steps/s of the same run: a machine-independent
bound on the wall time (about 0.25 s at 100,000 Pendulum steps/s)."""


def median_time(function: Callable[[], object], repeats: int) -> tuple[float, float, object]:
    """Median wall time and median process CPU time (s) of ``repeats`` calls, and the last result.

    On a busy machine the CPU time of a single-threaded step is closer to its wall time on a quiet one.
    """
    walls, cpus, result = [], [], None
    for _ in range(repeats):
        wall, cpu = time.perf_counter(), time.process_time()
        result = function()
        cpus.append(time.process_time() - cpu)
        walls.append(time.perf_counter() - wall)
    return float(np.median(walls)), float(np.median(cpus)), result


def hmmlearn_model(start, n_iter: int, tol: float, implementation: str) -> CategoricalHMM:
    """hmmlearn's CategoricalHMM set to ``start``, ML updates (priors 1), no own initialisation."""
    model = CategoricalHMM(
        start.n_states,
        n_features=start.n_symbols,
        init_params="",
        n_iter=n_iter,
        tol=tol,
        implementation=implementation,
    )
    model.startprob_, model.transmat_ = start.startprob.copy(), start.transmat.copy()
    model.emissionprob_ = start.emissionprob.copy()
    return model


def main() -> int:
    parser = script_parser(__doc__)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--json", type=Path, default=None, help="also write the figures to this JSON file")
    args = parser.parse_args()

    model_style = DrivingStyle(speed_mps=26.0, steer_noise_rad=0.006)  # a "model" close to the human
    human = synthetic_trajectory(N_SAMPLES, CALM, 1)
    model = synthetic_trajectory(N_SAMPLES, model_style, 2)
    rollout = synthetic_trajectory(N_SAMPLES, AGGRESSIVE, 3)
    StochasticSimilarity(random_state=0).fit(human[:4_000]).score(model[:4_000])  # compile / load caches

    rows: list[tuple[str, float, float, float | None]] = []  # name, wall s, cpu s, target s
    results: dict[str, object] = {"load_average": os.getloadavg(), "cpus": os.cpu_count()}
    wall, cpu, symboliser = median_time(lambda: Symboliser(random_state=0).fit(human), args.repeats)
    rows.append(("features + LBG codebook (128)", wall, cpu, None))
    reference_symbols = symboliser.transform_group(human)
    wall, cpu, _ = median_time(
        lambda: HMMSettings().fit(reference_symbols, symboliser.n_symbols), args.repeats
    )
    rows.append(("one HMM fit (3 restarts)", wall, cpu, None))
    for n_jobs in (1, 2):

        def sigma_pair(n_jobs: int = n_jobs) -> tuple[float, StochasticSimilarity]:
            fitted = StochasticSimilarity(random_state=0, n_jobs=n_jobs).fit(human)
            return fitted.score(model), fitted

        wall, cpu, (sigma, fitted) = median_time(sigma_pair, args.repeats)
        rows.append((f"sigma(human, model), n_jobs={n_jobs}", wall, cpu, TARGET_SIGMA_S))
        wall, cpu, score = median_time(lambda fitted=fitted: fitted.score(rollout), args.repeats)
        rows.append((f"score one rollout, n_jobs={n_jobs}", wall, cpu, TARGET_SCORE_S))
    results["pipeline_s"] = {name: {"wall": w, "cpu": c, "target": t} for name, w, c, t in rows}
    results["sigma_human_model"], results["sigma_human_rollout"] = sigma, score
    symbols = fitted.reference_symbols_[0]

    # one EM iteration from the same start, for the same number of iterations; hmmlearn runs with BLAS
    # limited to one thread too (it can only help it on a busy machine)
    start = random_start(8, fitted.n_symbols, np.random.default_rng(0))
    ours_s, _, (_, ours_ll, _, _) = median_time(
        lambda: baum_welch(start, symbols, tol=-np.inf, max_iter=EM_ITERATIONS), args.repeats
    )
    em = {"ours": (ours_s / EM_ITERATIONS, ours_ll)}
    for implementation in ("scaling", "log"):

        @single_blas_thread
        def run(implementation: str = implementation) -> float:
            reference = hmmlearn_model(start, EM_ITERATIONS, -np.inf, implementation).fit(symbols[:, None])
            return float(reference.score(symbols[:, None]))

        seconds, _, log_likelihood = median_time(run, max(3, args.repeats // 2))
        em[f"hmmlearn {implementation}"] = (seconds / EM_ITERATIONS, log_likelihood)

    # the whole reference fit: 3 restarts from the same starts; ours stops on the rule (gain < tol nats
    # per symbol), hmmlearn runs exactly as many iterations per restart, so both do the same EM steps
    rng = np.random.default_rng(1)
    starts = [random_start(8, fitted.n_symbols, rng) for _ in range(DEFAULT_RESTARTS)]
    ours_fit_s, _, ours_runs = median_time(
        lambda: [baum_welch(s, symbols, tol=DEFAULT_TOL) for s in starts], args.repeats
    )
    iterations = [run[2] for run in ours_runs]
    ours_best = max(run[1] for run in ours_runs)

    @single_blas_thread
    def hmmlearn_fit() -> float:
        fits = [
            hmmlearn_model(s, n, -np.inf, "scaling").fit(symbols[:, None])
            for s, n in zip(starts, iterations, strict=True)
        ]
        return max(float(f.score(symbols[:, None])) for f in fits)

    theirs_fit_s, _, theirs_best = median_time(hmmlearn_fit, max(3, args.repeats // 2))

    print(
        f"hcs_gym.similarity speed: {N_SAMPLES} samples x 5 dims -> {symbols.size} symbols, codebook "
        f"{fitted.n_symbols}, 8 states, {DEFAULT_RESTARTS} restarts, tol {DEFAULT_TOL} nats/symbol"
    )
    machine = machine_line()
    results["machine"] = machine
    print(f"{machine}; median of {args.repeats} runs\n")
    print(f"{'pipeline step':<38}{'wall':>10}{'cpu':>10}  {'target':<9}{'met':>4}")
    for name, wall, cpu, target in rows:
        verdict = ("yes" if wall <= target else "NO") if target is not None else ""
        goal = f"<= {target} s" if target is not None else ""
        print(f"{name:<38}{wall * 1e3:>7.1f} ms{cpu * 1e3:>7.1f} ms  {goal:<9}{verdict:>4}")
    print(f"(sigma human vs model {sigma:.3f}, human vs aggressive rollout {score:.3f})")
    sigma_wall_s = next(wall for name, wall, _, _ in rows if name.startswith("sigma") and "n_jobs=1" in name)
    pendulum = pendulum_steps_per_s()
    normalised = sigma_wall_s * pendulum
    verdict = "yes" if normalised <= SIGMA_NORMALISED_TARGET else "NO"
    print(
        f"sigma wall x Pendulum-v1 steps/s (same run, {pendulum:,.0f}): {normalised:,.0f} "
        f"(target <= {SIGMA_NORMALISED_TARGET:,}: {verdict})\n"
    )
    results["sigma_wall_x_pendulum_steps_per_s"] = normalised
    print(
        f"{'Baum-Welch, T=' + str(symbols.size) + ', 8 x ' + str(fitted.n_symbols):<38}"
        f"{'ms/iter':>9}{'ratio':>9}{'log-likelihood after ' + str(EM_ITERATIONS):>28}"
    )
    for name, (per_iter, log_likelihood) in em.items():
        print(f"{name:<38}{per_iter * 1e3:>9.3f}{per_iter / em['ours'][0]:>8.1f}x{log_likelihood:>28.6f}")
    print(
        f"\n{'reference HMM fit, iterations ' + '/'.join(map(str, iterations)):<38}{'time':>9}{'ratio':>9}"
        f"{'best log-likelihood':>28}"
    )
    print(f"{'ours':<38}{ours_fit_s * 1e3:>6.1f} ms{1.0:>8.1f}x{ours_best:>28.6f}")
    ratio = theirs_fit_s / ours_fit_s
    print(f"{'hmmlearn scaling':<38}{theirs_fit_s * 1e3:>6.1f} ms{ratio:>8.1f}x{theirs_best:>28.6f}")
    results.update(
        {
            "em_per_iteration_s": {k: v[0] for k, v in em.items()},
            "em_log_likelihood": {k: v[1] for k, v in em.items()},
            "fit_s": {"ours": ours_fit_s, "hmmlearn scaling": theirs_fit_s},
            "fit_iterations": iterations,
            "fit_best_log_likelihood": {"ours": ours_best, "hmmlearn scaling": theirs_best},
        }
    )
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
