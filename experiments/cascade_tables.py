"""Reproduce the article's Tables 1 and 2 (cascade learning) and time the cascade code.

Protocol (article, "Node-Decoupled Extended Kalman Filtering" and Tables 1-2): f1, f2, f3 of
eq. (8)-(10); per trial 1500 uniformly random training points and 1500 cross-validation points
on the function's interval; exactly 10 hidden units (no early stop); 25 seeded trials per row;
N = epochs (passes over the 1500 training patterns) to build the 10-unit network; e_RMS on the
cross-validation points in the function's own units; mean, standard deviation and median.

Table 1: {variable, sinusoidal, sigmoidal} x {quickprop, NDEKF}. Table 2: quickprop-trained
1-25-1 (76 parameters) and 1-10-5-1 (81) networks against the 10-unit variable cascade with NDEKF
(77). Both tables are printed beside the article's values (docs/article/tables.json).

Timings (2 cores; noisy on a shared machine, so every figure has a peer measured in the same run):
one 10-unit NDEKF fit on 1500 points (target <= 1 s; peer: the quickprop cascade), the whole of
Table 1 on both cores (target <= 5 min), and a driving-size fit - 20,000 patterns x 60 inputs x 2
outputs, 30 hidden units, 8 candidates per unit - on a synthetic stand-in for driving data
(target <= 5 min; peer: a torch MLP with about the same parameter count trained by Adam until it
reaches the cascade's validation error, or for at most 600 s).

Usage: ``python experiments/cascade_tables.py [--quick] [--jobs 2] [--out runs/cascade_tables]``.
The full protocol is the default (about 15 minutes on 2 cores); ``--quick`` runs 5 trials and a
5,000-pattern, 10-unit driving fit with a 120 s MLP budget. Results are also written as JSON and a
PNG plot to ``--out``.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from hcs_gym.reporting import add_out_argument, machine_line, script_parser

PAPER_TABLES = Path(__file__).resolve().parents[1] / "docs" / "article" / "tables.json"
FUNCTIONS: dict[str, tuple[Callable[[np.ndarray], np.ndarray], float]] = {
    "f1": (lambda x: x**3 + 0.3 * x**2 - 0.4 * x, 1.0),  # eq. (8), x in [-1, 1]
    "f2": (lambda x: 1.0 / (1.0 + x**2), 4.0),  # eq. (9), x in [-4, 4]
    "f3": (
        lambda x: 0.6 * np.sin(np.pi * x) + 0.3 * np.sin(3 * np.pi * x) + 0.1 * np.sin(5 * np.pi * x),
        1.0,
    ),
}
POOLS = ("variable", "sinusoidal", "sigmoidal")
TRAINERS = ("quickprop", "ndekf")
MLP_TOPOLOGIES = {"f1": [(25,), (10, 5)], "f2": [(25,)], "f3": [(25,)]}
N_POINTS = 1500
N_HIDDEN = 10


def trial_data(function: str, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """1500 training and 1500 cross-validation points, uniform on the function's interval."""
    f, half_width = FUNCTIONS[function]
    rng = np.random.default_rng(seed)
    x_train = rng.uniform(-half_width, half_width, (N_POINTS, 1))
    x_cv = rng.uniform(-half_width, half_width, (N_POINTS, 1))
    return x_train, f(x_train[:, 0]), x_cv, f(x_cv[:, 0])


def rms(prediction: np.ndarray, target: np.ndarray) -> float:
    return float(np.sqrt(np.mean((prediction - target) ** 2)))


def cascade_trial(function: str, pool: str, trainer: str, seed: int) -> dict[str, Any]:
    """One Table 1 network: 10 hidden units, no early stop, one thread (the pool runs 2 at once)."""
    from agents.cascade import CascadeRegressor

    x, y, x_cv, y_cv = trial_data(function, seed)
    start = time.perf_counter()
    model = CascadeRegressor(
        max_hidden_units=N_HIDDEN,
        activations=pool,
        trainer=trainer,
        patience=None,
        random_state=seed,
        n_jobs=1,
    ).fit(x, y)
    seconds = time.perf_counter() - start
    return {
        "function": function,
        "pool": pool,
        "trainer": trainer,
        "seed": seed,
        "epochs": model.n_epochs_,
        "e_rms": rms(model.predict(x_cv), y_cv),
        "seconds": seconds,
        "n_weights": model.n_weights_,
        "units": [h["activation"] for h in model.history_[1:]],
    }


def mlp_trial(function: str, hidden: tuple[int, ...], seed: int) -> dict[str, Any]:
    """One Table 2 multi-layer network trained by quickprop."""
    from agents.cascade.mlp import QuickpropMLP

    x, y, x_cv, y_cv = trial_data(function, seed)
    start = time.perf_counter()
    model = QuickpropMLP(hidden_layers=hidden, random_state=seed).fit(x, y)
    return {
        "function": function,
        "topology": "-".join(map(str, (1, *hidden, 1))),
        "seed": seed,
        "epochs": model.n_epochs_,
        "e_rms": rms(model.predict(x_cv), y_cv),
        "n_params": model.n_params_,
        "seconds": time.perf_counter() - start,
    }


def run_parallel(
    jobs: list[tuple[Callable[..., dict[str, Any]], tuple]], n_jobs: int, desc: str
) -> list[dict]:
    from joblib import Parallel, delayed
    from tqdm import tqdm

    with tqdm(total=len(jobs), desc=desc) as bar:
        results = []
        parallel = Parallel(n_jobs=n_jobs, return_as="generator_unordered")
        for result in parallel(delayed(function)(*args) for function, args in jobs):
            results.append(result)
            bar.update()
    return results


def stats(values: list[float]) -> tuple[float, float, float]:
    array = np.asarray(values, dtype=float)
    return float(array.mean()), float(array.std()), float(np.median(array))


def line(cells: list[tuple[object, str]]) -> str:
    """One table line from (value, format spec) pairs, joined by spaces."""
    return " ".join(format(value, spec) for value, spec in cells)


def summary_cells(n: tuple[float, float, float], e: tuple[float, float, float]) -> list[tuple[object, str]]:
    return [
        (n[0], "7.0f"),
        (n[1], "5.0f"),
        (n[2], "6.0f"),
        ("|", ""),
        (e[0], "10.2e"),
        (e[1], "8.1e"),
        (e[2], "8.1e"),
    ]


def table1(results: list[dict], paper: dict) -> tuple[str, list[dict]]:
    """Table 1 text (ours beside the article's) and per-row summaries."""
    names = ["", "units", "trainer", "N mean", "std", "median", "|", "e_RMS mean", "std", "median", "||"]
    specs = ["4", "10", "9", ">7", ">5", ">6", "", ">10", ">8", ">8", ""]
    header = line(list(zip(names, specs, strict=True))) + " article: "
    header += line([("N", ">5"), ("std", ">4"), ("e_RMS", ">8"), ("std", ">8")])
    lines = [
        "Table 1 - cascade learning, 10 hidden units, mean/std/median over trials",
        header,
        "-" * len(header),
    ]
    rows = []
    for function in FUNCTIONS:
        for pool in POOLS:
            row: dict[str, Any] = {"function": function, "pool": pool}
            for trainer in TRAINERS:
                key = (function, pool, trainer)
                chosen = [r for r in results if (r["function"], r["pool"], r["trainer"]) == key]
                n = stats([r["epochs"] for r in chosen])
                e = stats([r["e_rms"] for r in chosen])
                article = paper["table1"][trainer][function][pool]
                row[trainer] = {"N": n, "e_rms": e, "article": article, "trials": len(chosen)}
                ours = [(function, "4"), (pool, "10"), (trainer, "9"), *summary_cells(n, e), ("||", "")]
                theirs = [
                    (article[0], "5.0f"),
                    (article[1], "4.0f"),
                    (article[2], "8.1e"),
                    (article[3], "8.1e"),
                ]
                lines.append(line(ours) + " article: " + line(theirs))
            ndekf, quickprop = row["ndekf"], row["quickprop"]
            ours_wins = (ndekf["e_rms"][0] < quickprop["e_rms"][0], ndekf["N"][0] < quickprop["N"][0])
            article_wins = (
                ndekf["article"][2] < quickprop["article"][2],
                ndekf["article"][0] < quickprop["article"][0],
            )
            row["ndekf_beats_quickprop"] = {"ours": ours_wins, "article": article_wins}
            verdict = "as the article" if ours_wins == article_wins else "DIFFERS from the article"
            lines.append(
                f"{'':26}NDEKF lower in (e_RMS, N)? ours {ours_wins}, article {article_wins}: {verdict}"
            )
            rows.append(row)
        lines.append("")
    return "\n".join(lines), rows


def table2(
    mlp_results: list[dict], cascade_results: list[dict], cascade_rows: list[dict], paper: dict
) -> str:
    """Table 2 text: quickprop MLPs beside the 10-unit variable NDEKF cascade, ours and article's."""
    names = [
        ("", "4"),
        ("topology", "9"),
        ("params", ">6"),
        ("N mean", ">7"),
        ("median", ">6"),
        ("e_RMS mean", ">10"),
    ]
    header = (
        line([*names, ("median", ">8"), ("||", "")]) + " article: " + line([("N", ">5"), ("e_RMS", ">8")])
    )
    header += " || cascade: params N e_RMS | article N e_RMS"
    lines = [
        "Table 2 - multi-layer networks (quickprop) vs the variable cascade (NDEKF)",
        header,
        "-" * len(header),
    ]
    for function, topologies in MLP_TOPOLOGIES.items():
        row = next(r for r in cascade_rows if (r["function"], r["pool"]) == (function, "variable"))
        params = next(r["n_weights"] for r in cascade_results if r["function"] == function)
        cascade = [(params, "d"), (row["ndekf"]["N"][0], ".0f"), (row["ndekf"]["e_rms"][0], ".1e")]
        article_cascade = paper["table2"]["variable_cascade_ndekf"][function]
        for index, hidden in enumerate(topologies):
            topology = "-".join(map(str, (1, *hidden, 1)))
            chosen = [r for r in mlp_results if (r["function"], r["topology"]) == (function, topology)]
            n = stats([r["epochs"] for r in chosen])
            e = stats([r["e_rms"] for r in chosen])
            article = paper["table2"]["mlp_quickprop"][function][index]
            ours = [
                (function, "4"),
                (topology, "9"),
                (chosen[0]["n_params"], "6d"),
                (n[0], "7.0f"),
                (n[2], "6.0f"),
            ]
            ours += [(e[0], "10.2e"), (e[2], "8.1e"), ("||", "")]
            text = line(ours) + " article: " + line([(article[2], "5.0f"), (article[3], "8.1e")])
            text += " || cascade: " + line(cascade)
            text += " | article " + line([(article_cascade[1], ".0f"), (article_cascade[2], ".1e")])
            lines.append(text)
    return "\n".join(lines)


def driving_like(n_patterns: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A synthetic stand-in for HCS driving data (the env is another module): 60 inputs - five
    AR(1) state/command signals with 6-sample histories (30) and a 15-point preview of a smooth
    random road, (x, y) body-frame pairs (30) - and 2 outputs: a saturating steering law and a
    bang-bang-like force with a speed-tracking branch, plus 3 % noise (human variability)."""
    length = n_patterns + 10

    def ar1(alpha: float, size: int) -> np.ndarray:
        from scipy.signal import lfilter

        return lfilter([np.sqrt(1 - alpha**2)], [1, -alpha], rng.standard_normal(size))

    curvature = ar1(0.995, length + 15)
    signals = np.stack(
        [ar1(0.98, length), ar1(0.95, length), ar1(0.9, length), ar1(0.97, length), ar1(0.99, length)], 1
    )
    histories = np.stack([signals[10 - j : length - j] for j in range(6)], axis=2).reshape(n_patterns, -1)
    s = np.arange(1, 16) / 15.0
    ahead = np.stack([curvature[10 + j : length + j] for j in range(15)], 1)
    now = signals[10:length]
    preview_x = 100.0 * s * (1 - 0.02 * ahead**2)
    preview_y = 30.0 * s * np.cumsum(ahead, 1) / 15.0 + 0.3 * now[:, :1] * s
    x = np.hstack([histories, preview_x, preview_y])
    steer = 0.2 * np.tanh(
        0.08 * preview_y[:, 7]
        - 0.5 * now[:, 0]
        + 0.3 * now[:, 3]
        - 0.04 * now[:, 2] * np.abs(preview_y[:, 3])
    )
    braking = np.abs(ahead[:, 4]) + 0.3 * now[:, 1] > 1.0
    force = np.where(braking, -6000.0, 3000.0 * np.tanh(1.0 - now[:, 1])) + 500.0 * now[:, 4]
    y = np.stack([steer, force], 1)
    return x, y + rng.standard_normal(y.shape) * 0.03 * y.std(axis=0)


def standardised_rms(prediction: np.ndarray, target: np.ndarray, scale: np.ndarray) -> float:
    """Root mean over outputs of (e_RMS / target std)^2: one unit-free number for two outputs."""
    return float(np.sqrt(np.mean(((prediction - target) / scale) ** 2)))


def driving_benchmark(
    n_train: int, n_val: int, n_hidden: int, n_candidates: int, torch_budget_s: float
) -> dict:
    """The HCS-size fit, and a torch MLP with as many parameters trained by Adam to the same error."""
    import torch

    from agents.cascade import CascadeRegressor

    rng = np.random.default_rng(2024)
    x, y = driving_like(n_train + n_val, rng)
    x_train, y_train, x_val, y_val = x[:n_train], y[:n_train], x[n_train:], y[n_train:]
    scale = y_train.std(axis=0)
    start = time.perf_counter()
    cascade = CascadeRegressor(
        max_hidden_units=n_hidden, n_candidates=n_candidates, patience=None, random_state=0, verbose=True
    ).fit(x_train, y_train, x_val, y_val)
    cascade_seconds = time.perf_counter() - start
    cascade_error = standardised_rms(cascade.predict(x_val), y_val, scale)

    torch.manual_seed(0)
    torch.set_num_threads(2)
    n_params = cascade.n_weights_
    hidden = max(1, round((n_params - y.shape[1]) / (x.shape[1] + 1 + y.shape[1])))
    model = torch.nn.Sequential(
        torch.nn.Linear(x.shape[1], hidden), torch.nn.Tanh(), torch.nn.Linear(hidden, y.shape[1])
    )
    mean_x, std_x, mean_y = x_train.mean(0), x_train.std(0), y_train.mean(0)
    tx = torch.tensor((x_train - mean_x) / std_x, dtype=torch.float32)
    ty = torch.tensor((y_train - mean_y) / scale, dtype=torch.float32)
    vx = torch.tensor((x_val - mean_x) / std_x, dtype=torch.float32)
    optimiser = torch.optim.Adam(model.parameters(), lr=1e-3)
    generator = torch.Generator().manual_seed(0)
    start = time.perf_counter()
    epochs, mlp_error, reached = 0, np.inf, False
    while time.perf_counter() - start < torch_budget_s:
        for batch in torch.randperm(n_train, generator=generator).split(128):
            optimiser.zero_grad()
            loss = torch.mean((model(tx[batch]) - ty[batch]) ** 2)
            loss.backward()
            optimiser.step()
        epochs += 1
        with torch.no_grad():
            prediction = model(vx).numpy().astype(np.float64) * scale + mean_y
        mlp_error = standardised_rms(prediction, y_val, scale)
        if mlp_error <= cascade_error:
            reached = True
            break
    return {
        "patterns": n_train,
        "validation_patterns": n_val,
        "inputs": x.shape[1],
        "outputs": y.shape[1],
        "hidden_units": cascade.n_hidden_units_,
        "candidates": n_candidates,
        "cascade_epochs": cascade.n_epochs_,
        "cascade_seconds": cascade_seconds,
        "cascade_val_error": cascade_error,
        "cascade_params": n_params,
        "val_rms_per_output": cascade.history_[-1]["val_rms"],
        "mlp_hidden": hidden,
        "mlp_params": sum(p.numel() for p in model.parameters()),
        "mlp_epochs": epochs,
        "mlp_seconds": time.perf_counter() - start,
        "mlp_val_error": mlp_error,
        "mlp_reached": reached,
        "mlp_budget_seconds": torch_budget_s,
    }


def driving_lines(d: dict[str, Any]) -> list[str]:
    """The driving-size timing as printed lines."""
    size = f"{d['patterns']} patterns x {d['inputs']} inputs x {d['outputs']} outputs"
    per_output = ", ".join(f"{v:.4g}" for v in d["val_rms_per_output"])
    outcome = "reached it" if d["mlp_reached"] else f"did NOT reach it within {d['mlp_budget_seconds']:.0f} s"
    return [
        f"  driving-size fit: {size}, {d['hidden_units']} hidden units,"
        f" {d['candidates']} candidates per unit, {d['cascade_epochs']} epochs:"
        f" {d['cascade_seconds']:.0f} s (target <= 300 s)",
        f"    {d['cascade_params']} weights; validation e_RMS per output"
        f" {per_output}, standardised {d['cascade_val_error']:.4f}",
        f"  peer: torch MLP {d['inputs']}-{d['mlp_hidden']}-{d['outputs']} ({d['mlp_params']} parameters),"
        f" Adam lr 1e-3, batch 128, to the cascade's validation error: {outcome}"
        f" after {d['mlp_epochs']} epochs,",
        f"    {d['mlp_seconds']:.0f} s (validation {d['mlp_val_error']:.4f}); "
        f"time ratio cascade / MLP {d['cascade_seconds'] / max(d['mlp_seconds'], 1e-9):.2f}",
    ]


def single_fit_timing(repeats: int) -> dict[str, float]:
    """Median seconds of one 10-unit fit on 1500 f1 points, NDEKF vs quickprop, in this process."""
    cascade_trial("f1", "variable", "ndekf", 0)  # warm the numba cache
    timings = {}
    for trainer in TRAINERS:
        timings[trainer] = float(
            np.median([cascade_trial("f1", "variable", trainer, s)["seconds"] for s in range(repeats)])
        )
    return timings


def plot_table1(rows: list[dict], trials: int, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [f"{r['function']}\n{r['pool'][:4]}" for r in rows]
    positions = np.arange(len(rows))
    figure, axes = plt.subplots(2, 1, figsize=(11, 7), sharex=True)
    for offset, trainer, colour in [(-0.3, "quickprop", "tab:orange"), (0.1, "ndekf", "tab:blue")]:
        for axis, key, column in [(axes[0], "e_rms", 2), (axes[1], "N", 0)]:
            axis.bar(
                positions + offset,
                [r[trainer][key][0] for r in rows],
                0.2,
                color=colour,
                label=f"{trainer} (ours)",
            )
            axis.bar(
                positions + offset + 0.2,
                [r[trainer]["article"][column] for r in rows],
                0.2,
                color=colour,
                alpha=0.4,
                hatch="//",
                label=f"{trainer} (article)",
            )
    axes[0].set_yscale("log")
    axes[0].set_ylabel("mean cross-validation e_RMS")
    axes[1].set_ylabel("mean epochs N")
    axes[1].set_xticks(positions, labels)
    axes[0].legend(ncol=2, fontsize=8)
    axes[0].set_title(f"Table 1: cascade learning, {trials} trials x 10 hidden units (hatched: article)")
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def main(argv: list[str] | None = None) -> int:
    parser = script_parser(__doc__)
    parser.add_argument("--quick", action="store_true", help="5 trials and a small driving fit")
    parser.add_argument("--trials", type=int, default=None, help="trials per row (default 25, --quick 5)")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes for the tables (default 2)")
    parser.add_argument("--skip-driving", action="store_true", help="leave out the driving-size fit")
    add_out_argument(parser, "runs/cascade_tables", help="JSON and PNG output folder")
    args = parser.parse_args(argv)
    trials = args.trials or (5 if args.quick else 25)
    paper = json.loads(PAPER_TABLES.read_text())
    args.out.mkdir(parents=True, exist_ok=True)
    report: dict[str, Any] = {"trials": trials, "load_average_start": os.getloadavg()}

    single = single_fit_timing(repeats=3 if args.quick else 5)
    jobs = [
        (cascade_trial, (f, p, t, s))
        for f in FUNCTIONS
        for p in POOLS
        for t in TRAINERS
        for s in range(trials)
    ]
    start = time.perf_counter()
    cascade_results = run_parallel(jobs, args.jobs, "Table 1 networks")
    table1_seconds = time.perf_counter() - start
    text1, rows = table1(cascade_results, paper)
    mlp_jobs = [(mlp_trial, (f, h, s)) for f, hs in MLP_TOPOLOGIES.items() for h in hs for s in range(trials)]
    start = time.perf_counter()
    mlp_results = run_parallel(mlp_jobs, args.jobs, "Table 2 MLPs")
    table2_seconds = time.perf_counter() - start
    text2 = table2(mlp_results, cascade_results, rows, paper)
    driving = None
    if not args.skip_driving:
        size = (5000, 2000, 10) if args.quick else (20000, 5000, 30)
        driving = driving_benchmark(*size, n_candidates=8, torch_budget_s=120.0 if args.quick else 600.0)

    machine = machine_line()
    lines = [text1, text2, "", "Speed (peers measured in the same run)", f"  {machine}"]
    ratio = single["ndekf"] / single["quickprop"]
    lines.append(
        f"  one 10-unit network, 1500 f1 points, one thread: NDEKF {single['ndekf']:.2f} s (target <= 1 s); "
        f"peer quickprop cascade {single['quickprop']:.2f} s; ratio {ratio:.1f}"
    )
    per_trainer = {t: np.mean([r["seconds"] for r in cascade_results if r["trainer"] == t]) for t in TRAINERS}
    lines.append(
        f"  Table 1, {len(jobs)} networks on {args.jobs} workers: {table1_seconds:.0f} s wall"
        f" (target <= 300 s); mean per network NDEKF {per_trainer['ndekf']:.2f} s,"
        f" quickprop {per_trainer['quickprop']:.2f} s"
    )
    lines.append(
        f"  Table 2, {len(mlp_jobs)} quickprop MLPs on {args.jobs} workers: {table2_seconds:.0f} s wall"
    )
    if driving is not None:
        lines.extend(driving_lines(driving))
    report.update(
        {
            "load_average_end": os.getloadavg(),
            "machine": machine,
            "single_fit_seconds": single,
            "table1_seconds": table1_seconds,
            "table2_seconds": table2_seconds,
            "table1": rows,
            "cascade_results": cascade_results,
            "mlp_results": mlp_results,
            "driving": driving,
        }
    )
    lines.append(
        f"  load average at start {report['load_average_start']}, at end {report['load_average_end']}"
    )
    text = "\n".join(lines)
    print(text)
    (args.out / "cascade_tables.txt").write_text(text + "\n")
    (args.out / "cascade_tables.json").write_text(json.dumps(report, indent=1, default=float))
    plot_table1(rows, trials, args.out / "cascade_table1.png")
    print(f"wrote {args.out / 'cascade_tables.txt'}, .json and cascade_table1.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
