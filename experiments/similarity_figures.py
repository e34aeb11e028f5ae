"""Reproduce the article's Fig. 3: the similarity measure for known models (eq. 17, 20, 23).

(a) sigma of two single-state binomial models B_1 = [p1, 1 - p1], B_2 = [p2, 1 - p2] (eq. 20) over
    0 < p1, p2 < 1: the closed form (17) beside the implementation, which fits a single-state HMM to
    a sequence of ``--length`` symbols with exactly round(p T) ones and evaluates eq. (12)-(14).
(b) sigma[O(alpha1), O(alpha2)] for the two-state models lambda(alpha) of eq. (23), T = 10,000,
    two-state HMMs fitted by Baum-Welch. The row and column sequences are independent draws (never a
    sequence with itself), so the diagonal shows real similarity, not sigma(O, O) = 1.

Writes ``fig3a_binomial.png`` and ``fig3b_alpha.png`` (contour plots, lighter = more similar, as in the
article) under ``--out`` (default runs/figures) and prints a summary. It also prints a Table-3-style
matrix for synthetic drivers (:mod:`hcs_gym.similarity.synthetic`: a calm "human", an aggressive
"human" and a perturbed "model" of each; codebook 128, 8 states, one codebook fitted on the two
humans) and saves it as ``table3_synthetic.png`` - a demonstration of the pipeline, not the article's data.

    .venv/bin/python experiments/similarity_figures.py [--out runs/figures] [--grid 49] [--alphas 39]
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.colors
import matplotlib.pyplot as plt
import numpy as np

from hcs_gym.reporting import add_out_argument, add_seed_argument, machine_line, script_parser
from hcs_gym.similarity import DiscreteHMM, StochasticSimilarity, single_state_sigma
from hcs_gym.similarity.measure import HMMSettings, similarity_of_groups, symbol_group
from hcs_gym.similarity.synthetic import AGGRESSIVE, CALM, synthetic_trajectory


def binomial_sequence(p: float, length: int, rng: np.random.Generator) -> np.ndarray:
    """A shuffled 0/1 sequence with exactly round(p * length) zeros (symbol 0 has probability p)."""
    zeros = round(p * length)
    return rng.permutation(np.repeat([0, 1], [zeros, length - zeros]))


def alpha_model(alpha: float) -> DiscreteHMM:
    """lambda(alpha) of eq. (23)."""
    matrix = np.array([[1 + alpha, 1 - alpha], [1 - alpha, 1 + alpha]]) / 2
    return DiscreteHMM(np.array([0.5, 0.5]), matrix, matrix)


LINEAR_LEVELS = np.linspace(0.0, 1.0, 11)
NEAR_ONE_LEVELS = np.array([0.0, 0.2, 0.4, 0.6, 0.8, 0.9, 0.95, 0.98, 0.99, 0.995, 0.998, 0.999, 1.0])
"""Fig. 3(b) lies mostly above 0.9: levels dense near 1 show the ridge along alpha1 = alpha2."""


def contour(
    ax: plt.Axes,
    grid: np.ndarray,
    sigma: np.ndarray,
    label: str,
    title: str,
    levels: np.ndarray = LINEAR_LEVELS,
) -> None:
    """Filled contours of sigma (rows: first axis), grey: lighter = more similar, as in the article."""
    norm = matplotlib.colors.BoundaryNorm(levels, 256)
    filled = ax.contourf(grid, grid, sigma.T, levels=levels, cmap="gray", norm=norm, extend="both")
    ax.contour(grid, grid, sigma.T, levels=levels, colors="k", linewidths=0.4)
    ax.set_xlabel(f"{label}1")
    ax.set_ylabel(f"{label}2")
    ax.set_title(title)
    ax.set_aspect("equal")
    plt.colorbar(filled, ax=ax, fraction=0.046, pad=0.04, label="sigma")


def figure_a(n_grid: int, length: int, out: Path, seed: int) -> float:
    """Fig. 3(a); returns the largest |implementation - eq. (17)| over the grid."""
    p = np.linspace(0.0, 1.0, n_grid + 2)[1:-1]
    closed = np.array(
        [[single_state_sigma(np.array([a, 1 - a]), np.array([b, 1 - b])) for b in p] for a in p]
    )
    rng = np.random.default_rng(seed)
    groups = [symbol_group(binomial_sequence(value, length, rng), 2, f"O(p={value:.3f})") for value in p]
    fitted, _ = similarity_of_groups(groups, 2, HMMSettings(n_states=1, seed=seed), progress=True)
    worst = float(np.max(np.abs(fitted - closed)))
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.6), dpi=90)
    contour(axes[0], p, closed, "p", "eq. (17), closed form")
    contour(axes[1], p, fitted, "p", f"implementation: 1-state HMMs, T = {length}")
    fig.suptitle(f"Fig. 3(a): two binomial single-state models (eq. 20); max |difference| = {worst:.1e}")
    fig.tight_layout()
    fig.savefig(out / "fig3a_binomial.png")
    plt.close(fig)
    return worst


def figure_b(n_alphas: int, length: int, out: Path, seed: int) -> np.ndarray:
    """Fig. 3(b); returns sigma[O_first(alpha_i), O_second(alpha_j)]."""
    alphas = np.linspace(-1.0, 1.0, n_alphas + 2)[1:-1]
    rng = np.random.default_rng(seed)
    first = [alpha_model(a).sample(length, rng) for a in alphas]
    second = [alpha_model(a).sample(length, rng) for a in alphas]
    groups = [symbol_group(o, 2, "O(alpha)") for o in first + second]
    sigma, _ = similarity_of_groups(groups, 2, HMMSettings(n_states=2, seed=seed), progress=True)
    cross = sigma[:n_alphas, n_alphas:]
    fig, ax = plt.subplots(figsize=(6.2, 5.2), dpi=90)
    contour(
        ax, alphas, cross, "alpha", f"Fig. 3(b): sigma[O(alpha1), O(alpha2)], T = {length}", NEAR_ONE_LEVELS
    )
    fig.tight_layout()
    fig.savefig(out / "fig3b_alpha.png")
    plt.close(fig)
    return cross


def synthetic_table(out: Path, seed: int) -> None:
    """A Table-3-style matrix: two synthetic "humans" and a slightly different "model" of each."""
    calm_model = replace(CALM, steer_noise_rad=1.5 * CALM.steer_noise_rad, hold_s=1.2)
    aggressive_model = replace(AGGRESSIVE, steer_step_rad=0.02, hold_s=0.3)
    groups = {
        "Calm": [synthetic_trajectory(10_000, CALM, seed + i) for i in range(2)],
        "Calm's model": [synthetic_trajectory(10_000, calm_model, seed + 10 + i) for i in range(2)],
        "Aggressive": [synthetic_trajectory(10_000, AGGRESSIVE, seed + 20 + i) for i in range(2)],
        "Aggressive's model": [
            synthetic_trajectory(10_000, aggressive_model, seed + 30 + i) for i in range(2)
        ],
    }
    similarity = StochasticSimilarity(random_state=seed)
    print("Table-3-style matrix, synthetic drivers (2 x 10,000 samples per group):")
    similarity.similarity_matrix(
        groups, reference_groups=["Calm", "Aggressive"], path=out / "table3_synthetic.png"
    )


def main() -> int:
    parser = script_parser(__doc__)
    add_out_argument(parser, "runs/figures", help="directory for the PNGs")
    parser.add_argument("--grid", type=int, default=49, help="p values per axis in (0, 1) for (a)")
    parser.add_argument("--alphas", type=int, default=39, help="alpha values per axis in (-1, 1) for (b)")
    parser.add_argument("--length", type=int, default=10_000, help="symbols per sequence")
    add_seed_argument(parser)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    print(machine_line())

    start = time.perf_counter()
    worst = figure_a(args.grid, args.length, args.out, args.seed)
    print(
        f"Fig. 3(a): {args.grid}x{args.grid} grid, max |implementation - eq. (17)| = {worst:.2e} "
        f"({time.perf_counter() - start:.1f} s) -> {args.out / 'fig3a_binomial.png'}"
    )
    start = time.perf_counter()
    cross = figure_b(args.alphas, args.length, args.out, args.seed)
    n = cross.shape[0]
    row_best = np.mean(np.argmax(cross, axis=1) == np.arange(n))
    near = np.abs(np.argmax(cross, axis=1) - np.arange(n)) <= 1
    print(
        f"Fig. 3(b): {n}x{n} alphas, independent draws ({time.perf_counter() - start:.1f} s) -> "
        f"{args.out / 'fig3b_alpha.png'}"
    )
    print(f"  row maximum on the diagonal: {row_best:.0%}, within one grid step: {np.mean(near):.0%}")
    print(
        f"  sigma(alpha1 -> 1, alpha2 -> -1) = {cross[-1, 0]:.3f}, sigma(-1, 1) = {cross[0, -1]:.3f}, "
        f"centre sigma(0, 0) = {cross[n // 2, n // 2]:.4f}, range [{cross.min():.3f}, {cross.max():.4f}]"
    )
    synthetic_table(args.out, args.seed)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
