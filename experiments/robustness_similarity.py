"""Similarity inputs for ``robustness.py``: degenerate references, short or malformed
trajectories, bad settings, symbols out of range, recordings of two sample rates."""

from __future__ import annotations

from typing import Any

import numpy as np
from robustness_cases import ACCEPT, NUMBER_WORDS, Case
from robustness_fixtures import Fixtures


def _measure(**params: Any) -> Any:
    from hcs_gym.similarity import StochasticSimilarity

    settings = {"codebook_size": 4, "n_states": 2, "n_restarts": 1, "max_iter": 5, "random_state": 0}
    return StochasticSimilarity(**{**settings, **params})


def _reference() -> np.ndarray:
    t = np.arange(600) * 0.02
    return np.column_stack(
        [20 + np.sin(t), np.cos(t), 0.1 * np.sin(3 * t), 0.01 * np.sin(t), 1000 * np.cos(2 * t)]
    )


def similarity_cases(fx: Fixtures) -> list[Case]:
    """Degenerate references, short or malformed trajectories, bad settings, other sample rates."""
    from hcs_gym.similarity import StochasticSimilarity, hmm_similarity
    from hcs_gym.similarity_study import load_driver_runs

    ref = _reference()
    nan_ref = ref.copy()
    nan_ref[10, 2] = np.nan
    inf_ref = ref.copy()
    inf_ref[10, 0] = np.inf
    words = ("reference", "trajectory", "group")
    fit_bad = [
        (
            "all-constant reference",
            np.ones((600, 5)),
            words,
            ("constant", "variance", "degenerate", "variation"),
        ),
        (
            "all-zero reference",
            np.zeros((600, 5)),
            words,
            ("constant", "zero", "variance", "degenerate", "variation"),
        ),
        ("reference of one sample (T=1)", ref[:1], words, ("frame", "samples", "short")),
        (
            "reference of exactly one frame (T=16)",
            ref[:16],
            words,
            ("frame", "samples", "short", "codebook", "symbols"),
        ),
        ("NaN in the reference", nan_ref, words, ("nan", "finite")),
        ("inf in the reference", inf_ref, words, ("inf", "finite")),
        ("1-D reference", ref[:, 0], words, ("shape", "(t, d)", "2-d")),
        ("empty list", [], words, ("no trajectories", "empty")),
        ("the string 'abc'", "abc", words, ("str", "must")),
        ("None", None, words, ("none", "must")),
    ]
    cases = [
        Case(
            "similarity inputs",
            "StochasticSimilarity.fit",
            t,
            names=n,
            problems=p,
            call=lambda v=v: _measure().fit(v),
        )
        for t, v, n, p in fit_bad
    ]
    fitted = StochasticSimilarity.load(fx.measure)
    score_bad = [
        ("trajectory of one sample (T=1)", ref[:1], ("frame", "samples", "short")),
        ("3 channels against a 5-channel reference", ref[:, :3], ("channel", "dimension", "column", "5")),
        ("NaN in the trajectory", nan_ref, ("nan", "finite")),
    ]
    cases += [
        Case(
            "similarity inputs",
            "StochasticSimilarity.score",
            t,
            names=words,
            problems=p,
            call=lambda v=v: fitted.score(v),
        )
        for t, v, p in score_bad
    ]
    cases.append(
        Case(
            "similarity inputs",
            "StochasticSimilarity.score",
            "all-constant trajectory (a car standing still: valid to score; docs, Similarity)",
            ACCEPT,
            call=lambda: fitted.score(np.ones((600, 5))),
            accept_check=lambda s: None if 0.0 <= s < 0.5 else f"sigma {s} of a constant trajectory",
        )
    )
    cases.append(
        Case(
            "similarity inputs",
            "StochasticSimilarity.score",
            "trajectory of exactly one frame (T=16: one symbol has no sigma; docs, Similarity)",
            names=("symbol",),
            problems=("cannot give", "at least"),
            call=lambda: fitted.score(ref[:16]),
        )
    )
    cases.append(
        Case(
            "similarity inputs",
            "StochasticSimilarity.score",
            "before fit",
            names=("fit",),
            problems=("not fitted", "fit"),
            call=lambda: _measure().score(ref),
        )
    )
    settings = [
        ("codebook_size=0", {"codebook_size": 0}),
        ("codebook_size=3", {"codebook_size": 3}),
        ("codebook_size=10**9", {"codebook_size": 10**9}),
        ("codebook_size=2.5", {"codebook_size": 2.5}),
        ("frame=0", {"frame": 0}),
        ("frame=1", {"frame": 1}),
        ("frame=10**9", {"frame": 10**9}),
        ("n_states=0", {"n_states": 0}),
        ("n_states=10**9", {"n_states": 10**9}),
        ("eps=-1", {"eps": -1.0}),
        ("eps=nan", {"eps": np.nan}),
        ("max_iter=0", {"max_iter": 0}),
        ("n_restarts=0", {"n_restarts": 0}),
        ("transforms=['bogus'] * 5", {"transforms": ["bogus"] * 5}),
        ("random_state=-1", {"random_state": -1}),
    ]
    for text, params in settings:
        (name,) = params
        cases.append(
            Case(
                "similarity inputs",
                "StochasticSimilarity",
                text,
                names=(name, name.replace("_", " ")),
                problems=(*NUMBER_WORDS, "power of 2", "unknown", "fft"),
                call=lambda p=params: _measure(**p).fit(ref),
            )
        )
    symbols = np.arange(40) % 4
    for text, o1, words_ in (
        ("negative symbols", -symbols - 1, ("negative", "range", ">= 0", "must")),
        ("symbols beyond n_symbols", symbols + 10, ("range", "n_symbols", "must")),
        ("empty sequences", np.array([], dtype=int), ("empty", "no symbols", "at least")),
        ("float symbols 0.5", symbols + 0.5, ("integer", "int", "must")),
    ):
        cases.append(
            Case(
                "similarity inputs",
                "hmm_similarity",
                text,
                names=("symbol", "O1", "sequence"),
                problems=words_,
                call=lambda o=o1: hmm_similarity(o, symbols, n_states=2, n_symbols=4),
            )
        )
    cases.append(
        Case(
            "similarity inputs",
            "load_driver_runs",
            "datasets of two sample rates (0.02 s and 0.04 s)",
            names=(fx.dataset_ar2.name, "dt", "step"),
            problems=("step", "period", "differ", "dt"),
            call=lambda: load_driver_runs([fx.dataset, fx.dataset_ar2]),
        )
    )
    return cases
