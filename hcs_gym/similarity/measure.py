"""The stochastic similarity measure sigma between trajectories (article eq. 12–14, Fig. 2).

Every symbol sequence (or group of sequences) O_j trains its own HMM lambda_j; every model is
smoothed to lambda-hat_j (entries floored at eps = 1e-4, rows renormalised) and every sequence is
evaluated on every model: ``P_ij = P(O_i | lambda-hat_j)^(1/T_i)`` (eq. 12–13, natural logs here), and
``sigma(O_1, O_2) = sqrt(P_21 P_12 / (P_11 P_22))`` (eq. 14), computed in the log domain. sigma is never
clipped: 0 <= sigma <= 1 is proven only for single-state models (eq. 17–19), a multi-state value
above 1 is a finding to report.

Every HMM of one comparison starts from the same seeded random starts, so ``sigma(O, O) = 1`` and
``sigma(O_1, O_2) = sigma(O_2, O_1)`` hold exactly.

A group of a single symbol (one frame in all) has no sigma: its HMM sees no transition, so its
transition matrix stays at the random start; it raises ValueError. Fewer symbols than HMM states
give a sigma, but an unidentifiable model (the wrapper and the study refuse them).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hcs_gym.checks import NotFittedError, check_seed, is_integer
from hcs_gym.files import ModelFileError, check_array, read_model_file, write_model_file
from hcs_gym.similarity.hmm import (
    DEFAULT_MAX_ITER,
    DEFAULT_RESTARTS,
    DEFAULT_TOL,
    DiscreteHMM,
    HMMFit,
    check_hmm_counts,
    check_symbols,
    fit_hmm,
    sequence_bounds,
)
from hcs_gym.similarity.symbolise import CodebookSize, Symboliser
from hcs_gym.similarity.table import SimilarityMatrix
from hcs_gym.similarity.trajectories import as_sampled_group

SymbolGroup = tuple[np.ndarray, np.ndarray]
"""Symbols of one or more sequences, concatenated, and each sequence's length."""
FORMAT_NAME = "hcs-gym/stochastic-similarity"
FORMAT_VERSION = 3
"""Version of the saved-reference file (:meth:`StochasticSimilarity.save`); 3 added the channel roles
and the sample period."""
_WHAT = "StochasticSimilarity"
_ARRAYS = (
    "scale",
    "codewords",
    "startprob",
    "transmat",
    "emissionprob",
    "reference_symbols",
    "reference_lengths",
)


def _check_stored_arrays(header: Mapping[str, Any], arrays: Mapping[str, np.ndarray], n_states: int) -> None:
    """ValueError naming the array whose shape does not fit the saved header (codebook of
    ``codebook_size`` codewords of d * (frame / 2 + 1) features, one scale per channel, HMMs of
    ``n_states`` states over the codebook's symbols) or that holds NaN or infinity. A measure fitted
    with ``codebook_size="auto"`` has as many codewords as its stored codebook has rows."""
    channels, frame = len(header["transforms"]), int(header["frame"])
    size = header["codebook_size"]
    codewords = arrays.get("codewords")
    codebook = int(size) if size != "auto" or not isinstance(codewords, np.ndarray) else len(codewords)
    features = channels * (frame // 2 + 1)
    check_array(arrays, "scale", (channels,), why="one per channel of the header's transforms", positive=True)
    check_array(arrays, "codewords", (codebook, features), why="codebook_size x channels x (frame / 2 + 1)")
    check_array(arrays, "startprob", (n_states,), why="the header's n_states")
    check_array(arrays, "transmat", (n_states, n_states), why="n_states x n_states")
    check_array(arrays, "emissionprob", (n_states, codebook), why="n_states x codebook_size")
    for name in ("reference_symbols", "reference_lengths"):
        check_array(arrays, name, (arrays[name].size,), why="a vector")


def sigma_from_log_likelihoods(per_symbol: np.ndarray) -> np.ndarray:
    """sigma_ij from ``per_symbol[i, j] = log P(O_i | lambda-hat_j) / T_i`` (eq. 14 in logs), unclipped.

    ``sigma_ij = exp((L_ij + L_ji - L_ii - L_jj) / 2)``. Raises ValueError when an entry is NaN or the
    self terms are not finite (then no sigma exists); a -inf cross term gives sigma = 0.
    """
    per_symbol = np.asarray(per_symbol, dtype=np.float64)
    if per_symbol.ndim != 2 or per_symbol.shape[0] != per_symbol.shape[1]:
        raise ValueError(f"per-symbol log-likelihoods must be a square matrix, got shape {per_symbol.shape}")
    diagonal = np.diag(per_symbol)
    if np.any(np.isnan(per_symbol)) or not np.all(np.isfinite(diagonal)):
        raise ValueError(
            "per-symbol log-likelihoods hold NaN, or a sequence is impossible under its own model"
        )
    # (L_ij + L_ji) - (L_ii + L_jj): both sums commute in floating point, so sigma is exactly symmetric
    exponent = 0.5 * ((per_symbol + per_symbol.T) - (diagonal[:, None] + diagonal[None, :]))
    return np.exp(exponent)


@dataclass(frozen=True)
class HMMSettings:
    """How every HMM of a comparison is fitted and smoothed (shared by all modules of this package).

    Attributes:
        n_states: hidden states n (8 in the article).
        eps: smoothing floor of lambda-hat (1e-4 in the article).
        tol: Baum–Welch stops when an iteration gains less than ``tol`` nats per symbol.
        max_iter: EM iteration cap per restart.
        n_restarts: seeded random starts, the best log-likelihood kept.
        seed: seed of the starts, the same for every model of a comparison.
        n_jobs: threads running restarts at once.
    """

    n_states: int = 8
    eps: float = 1e-4
    tol: float = DEFAULT_TOL
    max_iter: int = DEFAULT_MAX_ITER
    n_restarts: int = DEFAULT_RESTARTS
    seed: int = 0
    n_jobs: int = 1

    def __post_init__(self) -> None:
        check_hmm_counts(self.n_states, self.max_iter, self.n_restarts)
        if not 0.0 <= self.eps < 1.0:
            raise ValueError(f"eps must be in [0, 1), got {self.eps}")

    def fit(self, group: SymbolGroup, n_symbols: int) -> tuple[HMMFit, DiscreteHMM]:
        """Fit lambda on a symbol group; return the fit and lambda-hat."""
        symbols, lengths = group
        result = fit_hmm(
            symbols,
            self.n_states,
            n_symbols,
            lengths=lengths,
            tol=self.tol,
            max_iter=self.max_iter,
            n_restarts=self.n_restarts,
            random_state=self.seed,
            n_jobs=self.n_jobs,
        )
        return result, result.model.smoothed(self.eps)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-compatible settings."""
        return asdict(self)


SCORED = " (the scored trajectory)"
"""What :meth:`StochasticSimilarity.symbols` calls each of its trajectories in a message."""


def seed_from(random_state: int | np.random.Generator | None) -> int:
    """One integer seed from an int, a Generator (one draw) or None (fresh entropy)."""
    if is_integer(random_state):
        return check_seed(random_state, "random_state")
    return int(np.random.default_rng(random_state).integers(2**63 - 1))


def symbol_group(sequences: np.ndarray | Sequence[np.ndarray], n_symbols: int, name: str) -> SymbolGroup:
    """A :data:`SymbolGroup` from one 1-D symbol sequence or a sequence of them, checked against L."""
    if isinstance(sequences, np.ndarray) and sequences.ndim == 1:
        sequences = [sequences]
    checked = [check_symbols(s, n_symbols, f"{name}[{i}]") for i, s in enumerate(sequences)]
    if not checked:
        raise ValueError(f"{name} holds no symbol sequences")
    return np.concatenate(checked), np.array([s.shape[0] for s in checked], dtype=np.int64)


def check_group(group: SymbolGroup, n_symbols: int, name: str = "symbols") -> SymbolGroup:
    """Validate a :data:`SymbolGroup` (symbols in [0, n_symbols), lengths summing to their number, at
    least 2 symbols: one gives no transition to learn, no sigma)."""
    symbols = check_symbols(group[0], n_symbols, name)
    lengths = np.asarray(group[1], dtype=np.int64)
    sequence_bounds(symbols.shape[0], lengths)
    if symbols.shape[0] < 2:
        raise ValueError(
            f"{name}: {symbols.shape[0]} symbol (one frame) cannot give a sigma - its HMM learns no "
            "transition from it; give at least 2 symbols (one frame and a half)"
        )
    return symbols, lengths


def per_symbol_log_likelihood(group: SymbolGroup, model: DiscreteHMM) -> float:
    """log P(O | lambda) / T over a group (T = its total number of symbols)."""
    symbols, lengths = group
    return model.log_likelihood(symbols, lengths) / symbols.shape[0]


def cross_log_likelihoods(groups: Sequence[SymbolGroup], models: Sequence[DiscreteHMM]) -> np.ndarray:
    """``L[i, j] = log P(O_i | models[j]) / T_i`` for every group and model."""
    return np.array([[per_symbol_log_likelihood(g, m) for m in models] for g in groups])


def similarity_of_groups(
    groups: Sequence[SymbolGroup], n_symbols: int, settings: HMMSettings, progress: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Fit one HMM per group and return (sigma matrix, per-symbol log-likelihood matrix).

    ``progress`` shows a tqdm bar over the fits.
    """
    from tqdm.auto import tqdm

    models = [settings.fit(g, n_symbols)[1] for g in tqdm(groups, desc="HMM fits", disable=not progress)]
    per_symbol = cross_log_likelihoods(groups, models)
    return sigma_from_log_likelihoods(per_symbol), per_symbol


def hmm_similarity(
    O1: np.ndarray | Sequence[np.ndarray],
    O2: np.ndarray | Sequence[np.ndarray],
    n_states: int = 8,
    n_symbols: int | None = None,
    *,
    eps: float = 1e-4,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    n_restarts: int = DEFAULT_RESTARTS,
    random_state: int | np.random.Generator | None = 0,
    n_jobs: int = 1,
) -> float:
    """sigma(O1, O2) of two symbol sequences (or groups of sequences), eq. (12)–(14).

    Args:
        O1, O2: 1-D integer symbol sequences in [0, n_symbols), or lists of them.
        n_states: HMM states n.
        n_symbols: alphabet size L (default: largest symbol of either + 1). It matters: smoothing
            floors all L emission entries. Symbols outside [0, L) raise ValueError.
        eps, tol, max_iter, n_restarts, n_jobs: see :class:`HMMSettings`.
        random_state: seed of the HMMs' random starts (both models use the same starts).
    """
    if n_symbols is None:
        n_symbols = 1 + max(
            int(symbol_group(o, np.iinfo(np.int64).max, name)[0].max())
            for o, name in ((O1, "O1"), (O2, "O2"))
        )
    settings = HMMSettings(n_states, eps, tol, max_iter, n_restarts, seed_from(random_state), n_jobs)
    groups = [symbol_group(O1, n_symbols, "O1"), symbol_group(O2, n_symbols, "O2")]
    return float(similarity_of_groups(groups, n_symbols, settings)[0][0, 1])


def single_state_sigma(b1: np.ndarray, b2: np.ndarray) -> float:
    """Closed form (17) for single-state models: ``prod_k (b1k / b2k)^((b2k - b1k) / 2)``.

    Symbols with probability 0 under both models contribute a factor 1; 0 under one only gives 0.
    """
    b1 = np.asarray(b1, dtype=np.float64)
    b2 = np.asarray(b2, dtype=np.float64)
    if b1.shape != b2.shape or b1.ndim != 1:
        raise ValueError(f"b1 and b2 must be distributions over the same symbols, got {b1.shape}, {b2.shape}")
    used = (b1 > 0) | (b2 > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = (b2[used] - b1[used]) * (np.log(b1[used]) - np.log(b2[used]))
    return float(np.exp(0.5 * np.sum(terms)))


class StochasticSimilarity:
    """sigma of trajectories against a human reference: symbols (features + LBG) and HMMs, eq. (12)–(14).

    ``fit(reference)`` fits the per-dimension PSD scaling, the codebook and the reference HMM once, on
    the reference alone; ``score(trajectories)`` converts the trajectories on the reference's scale,
    fits their own HMM with the same settings and returns sigma against the reference (unclipped).

    Args:
        frame: samples per frame k (16), 50 % overlap, full frames only.
        codebook_size: LBG codewords 2^m (128), at most 2^16, or ``"auto"`` (:class:`Symboliser`).
        n_states: HMM states (8), at most 1,000 (the HMM's A matrix is n^2).
        eps: smoothing floor of lambda-hat (1e-4).
        transforms: "fft"/"fwt" per trajectory dimension; default from the channel roles (state ->
            FFT, command -> FWT).
        channels: the role (``"state"``/``"command"``) of each column of a bare array; without them
            only the env's 5-column layout is accepted (episodes and ``SampledTrajectory`` carry theirs).
        sample_period_s: sample period of bare arrays, s (default the env's ``DT_S``, 0.02 s). The
            measure works at its references' rate and resamples anything else to it (:class:`Symboliser`).
        min_frames: skip pieces with fewer full frames, with a warning (``None``: refuse pieces shorter
            than one frame).
        tol, max_iter, n_restarts, n_jobs: the Baum–Welch stopping rule and restarts (:class:`HMMSettings`).
        random_state: seed in [0, 2**63) of the LBG splits and the HMM starts; fixed -> deterministic
            results. Every argument is checked when ``fit`` starts (a ValueError naming it).

    Fitted attributes: ``symboliser_`` (with ``channels_``, ``sample_period_s_``, ``codebook_size_``,
    ``n_skipped_``), ``settings_``, ``reference_symbols_`` (a :data:`SymbolGroup`),
    ``reference_fit_`` (:class:`HMMFit`), ``reference_model_`` (lambda-hat), ``reference_log_likelihood_``
    (per-symbol log P(O_ref | lambda-hat_ref)); :meth:`similarity_matrix` keeps the symboliser it used in
    ``matrix_symboliser_``.
    """

    def __init__(
        self,
        frame: int = 16,
        codebook_size: CodebookSize = 128,
        n_states: int = 8,
        eps: float = 1e-4,
        *,
        transforms: Sequence[str] | None = None,
        channels: Sequence[str] | None = None,
        sample_period_s: float | None = None,
        min_frames: int | None = None,
        tol: float = DEFAULT_TOL,
        max_iter: int = DEFAULT_MAX_ITER,
        n_restarts: int = DEFAULT_RESTARTS,
        n_jobs: int = 1,
        random_state: int | None = None,
    ) -> None:
        self.frame = frame
        self.codebook_size = codebook_size
        self.n_states = n_states
        self.eps = eps
        self.transforms = None if transforms is None else tuple(transforms)
        self.channels = None if channels is None else tuple(channels)
        self.sample_period_s = sample_period_s
        self.min_frames = min_frames
        self.tol = tol
        self.max_iter = max_iter
        self.n_restarts = n_restarts
        self.n_jobs = n_jobs
        self.random_state = random_state

    # -- fitting ------------------------------------------------------------------------------------

    def _seeds(self) -> tuple[int, int]:
        """(LBG seed, HMM seed), both derived from ``random_state``."""
        lbg_seed, hmm_seed = np.random.SeedSequence(seed_from(self.random_state)).generate_state(2)
        return int(lbg_seed), int(hmm_seed)

    def _symboliser(self, lbg_seed: int) -> Symboliser:
        return Symboliser(
            self.frame,
            self.codebook_size,
            self.transforms,
            lbg_seed,
            channels=self.channels,
            sample_period_s=self.sample_period_s,
            min_frames=self.min_frames,
        )

    def _settings(self, hmm_seed: int) -> HMMSettings:
        return HMMSettings(
            self.n_states, self.eps, self.tol, self.max_iter, self.n_restarts, hmm_seed, self.n_jobs
        )

    def fit(self, reference_trajectories: Any) -> StochasticSimilarity:
        """Fit scaling, codebook and reference HMM on the reference trajectories (one, a sequence, or
        a mapping of named groups)."""
        lbg_seed, hmm_seed = self._seeds()
        symboliser, settings = self._symboliser(lbg_seed), self._settings(hmm_seed)  # both check arguments
        group = symboliser.symbols_of_features(symboliser.fit_features(reference_trajectories))
        group = check_group(group, symboliser.n_symbols, "reference")
        self._set_reference(symboliser, settings, group)
        return self

    # -- files ---------------------------------------------------------------------------------------

    def to_arrays(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """(JSON-able header fields, named arrays) of the fitted reference: its scaling, codebook,
        fitted HMM and symbols, so that a rebuilt object scores exactly like this one."""
        self._check_fitted()
        symboliser, fit = self.symboliser_, self.reference_fit_
        header = {
            "frame": symboliser.frame,
            "codebook_size": self.codebook_size,
            "transforms": list(symboliser.transforms_),
            "channels": list(symboliser.channels_),
            "sample_period_s": symboliser.sample_period_s_,
            "min_frames": self.min_frames,
            "settings": self.settings_.to_dict(),
            "random_state": self.random_state,
            "fit": {
                "log_likelihood": fit.log_likelihood,
                "n_iter": fit.n_iter,
                "converged": fit.converged,
                "restart": fit.restart,
            },
        }
        arrays = {
            "scale": symboliser.scale_,
            "codewords": symboliser.codebook_.codewords,
            "startprob": fit.model.startprob,
            "transmat": fit.model.transmat,
            "emissionprob": fit.model.emissionprob,
            "reference_symbols": self.reference_symbols_[0],
            "reference_lengths": self.reference_symbols_[1],
        }
        return header, arrays

    @classmethod
    def from_arrays(cls, header: Mapping[str, Any], arrays: Mapping[str, np.ndarray]) -> StochasticSimilarity:
        """The fitted object :meth:`to_arrays` described; KeyError, TypeError or ValueError when the
        header or the arrays are incomplete or inconsistent (every array's shape is checked against
        the header, its values for NaN and infinity)."""
        settings = HMMSettings(**header["settings"])
        _check_stored_arrays(header, arrays, settings.n_states)
        similarity = cls(
            frame=header["frame"],
            codebook_size=header["codebook_size"],
            n_states=settings.n_states,
            eps=settings.eps,
            transforms=header["transforms"],
            channels=header["channels"],
            sample_period_s=header["sample_period_s"],
            min_frames=header["min_frames"],
            tol=settings.tol,
            max_iter=settings.max_iter,
            n_restarts=settings.n_restarts,
            n_jobs=settings.n_jobs,
            random_state=header["random_state"],
        )
        symboliser = Symboliser.from_fitted(
            header["frame"],
            header["transforms"],
            arrays["scale"],
            arrays["codewords"],
            header["channels"],
            header["sample_period_s"],
        )
        model = DiscreteHMM(arrays["startprob"], arrays["transmat"], arrays["emissionprob"])
        fit = HMMFit(model, **header["fit"])
        group = (arrays["reference_symbols"].astype(np.int64), arrays["reference_lengths"].astype(np.int64))
        similarity._set_reference(symboliser, settings, group, fit)
        return similarity

    def save(self, path: str | Path) -> Path:
        """Write the fitted reference to an ``.npz`` model file (:mod:`hcs_gym.files`: no pickle,
        versioned, written beside and renamed; ``.npz`` appended if missing); returns the path."""
        header, arrays = self.to_arrays()
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        return write_model_file(path, FORMAT_NAME, FORMAT_VERSION, header, arrays)

    @classmethod
    def load(cls, path: str | Path) -> StochasticSimilarity:
        """Read a fitted reference written by :meth:`save`; a missing, damaged or foreign file raises
        :class:`hcs_gym.files.ModelFileError` (a ValueError) naming it."""
        header, arrays = read_model_file(path, FORMAT_NAME, FORMAT_VERSION, what=_WHAT, required=_ARRAYS)
        try:
            return cls.from_arrays(header, arrays)
        except (KeyError, TypeError, ValueError) as error:
            raise ModelFileError(f"{path}: damaged {_WHAT} file ({error!r})") from error

    def _set_reference(
        self, symboliser: Symboliser, settings: HMMSettings, group: SymbolGroup, fit: HMMFit | None = None
    ) -> None:
        self.symboliser_ = symboliser
        self.settings_ = settings
        self.reference_symbols_ = group
        self.reference_fit_ = settings.fit(group, symboliser.n_symbols)[0] if fit is None else fit
        self.reference_model_ = self.reference_fit_.model.smoothed(settings.eps)
        self.reference_log_likelihood_ = per_symbol_log_likelihood(group, self.reference_model_)

    @property
    def fitted(self) -> bool:
        """Whether :meth:`fit` (or :meth:`load`) has given this object a reference."""
        return hasattr(self, "reference_model_")

    def _check_fitted(self) -> None:
        if not self.fitted:
            raise NotFittedError(
                "this StochasticSimilarity is not fitted: call fit(reference_trajectories) first"
            )

    # -- scoring ------------------------------------------------------------------------------------

    @property
    def n_symbols(self) -> int:
        """Size of the fitted codebook (the HMMs' alphabet)."""
        self._check_fitted()
        return self.symboliser_.n_symbols

    @property
    def min_samples(self) -> int:
        """Fewest samples a trajectory needs to be scored: one full frame."""
        return int(self.frame)

    def symbols(
        self,
        trajectories: Any,
        *,
        channels: Sequence[str] | None = None,
        sample_period_s: float | None = None,
    ) -> SymbolGroup:
        """Symbols of one trajectory or a group of them, on the reference's scale and codebook, at its
        rate; ``channels``/``sample_period_s`` describe bare arrays (default: the measure's own)."""
        self._check_fitted()
        group = described(trajectories, "trajectories", channels, sample_period_s, SCORED)
        return self.symboliser_.transform_group(group, "trajectories", SCORED)

    def log_likelihood(self, trajectories: Any, **description: Any) -> float:
        """Per-symbol log P(O | lambda-hat_ref) of trajectories (natural log; eq. 12's log P_i,ref)."""
        return per_symbol_log_likelihood(self.symbols(trajectories, **description), self.reference_model_)

    def score_symbols(self, group: SymbolGroup) -> float:
        """sigma of an already converted symbol group against the reference (unclipped)."""
        self._check_fitted()
        group = check_group(group, self.n_symbols)
        model = self.settings_.fit(group, self.n_symbols)[1]
        per_symbol = np.array(
            [
                [self.reference_log_likelihood_, per_symbol_log_likelihood(self.reference_symbols_, model)],
                [
                    per_symbol_log_likelihood(group, self.reference_model_),
                    per_symbol_log_likelihood(group, model),
                ],
            ]
        )
        return float(sigma_from_log_likelihoods(per_symbol)[0, 1])

    def score(self, trajectories: Any, **description: Any) -> float:
        """sigma between trajectories (one, or a group scored as one) and the fitted reference;
        ``channels=``/``sample_period_s=`` describe bare arrays (:meth:`symbols`)."""
        return self.score_symbols(self.symbols(trajectories, **description))

    def similarity_matrix(
        self,
        groups: Mapping[str, Any],
        reference_groups: Sequence[str] | None = None,
        *,
        channels: Sequence[str] | None = None,
        sample_period_s: float | None = None,
        path: str | Path | None = None,
        verbose: bool = True,
    ) -> SimilarityMatrix:
        """Table-3-style sigma between named groups of trajectories; printed, returned, saved as PNG if asked.

        Args:
            groups: name -> one trajectory or a sequence of trajectories (e.g. "Stan", "Stan's model").
            reference_groups: the names holding *human* data. One scaling and one codebook are fitted on
                all their trajectories together and used for every cell. ``None`` uses this object's
                fitted reference symboliser instead (call :meth:`fit` first).
            channels, sample_period_s: describe bare arrays (default: the measure's own).
            path: heatmap PNG to write (default ``None``: no file).
            verbose: print the table.
        """
        if not groups:
            raise ValueError("similarity_matrix needs at least one named group")
        labels = list(groups)
        groups = {name: described(groups[name], name, channels, sample_period_s) for name in labels}
        if reference_groups is None:
            self._check_fitted()
            symboliser, settings = self.symboliser_, self.settings_
            reference_names: tuple[str, ...] = ()
        else:
            reference_names = tuple(reference_groups)
            unknown = [name for name in reference_names if name not in groups]
            if not reference_names or unknown:
                raise ValueError(f"reference_groups {list(reference_names)} must name groups among {labels}")
            lbg_seed, hmm_seed = self._seeds()
            symboliser, settings = self._symboliser(lbg_seed), self._settings(hmm_seed)
            symboliser.fit({name: groups[name] for name in reference_names})
        self.matrix_symboliser_ = symboliser
        symbols = [
            check_group(symboliser.transform_group(groups[name], name), symboliser.n_symbols, name)
            for name in labels
        ]
        sigma, per_symbol = similarity_of_groups(symbols, symboliser.n_symbols, settings, progress=verbose)
        matrix = SimilarityMatrix(labels, sigma, per_symbol, reference_names)
        if verbose:
            print(matrix.format())
        if path is not None:
            matrix.save_png(path)
        return matrix


def described(
    trajectories: Any,
    name: str,
    channels: Sequence[str] | None,
    sample_period_s: float | None,
    what: str = "",
) -> Any:
    """``trajectories`` as they are, or - given ``channels``/``sample_period_s`` for bare arrays - as
    a list of :class:`~hcs_gym.similarity.trajectories.SampledTrajectory`."""
    if channels is None and sample_period_s is None:
        return trajectories
    return as_sampled_group(trajectories, name, channels, sample_period_s, what)
