"""Signal-to-symbol conversion: PSD features, reference scaling and an LBG codebook, fitted once.

:class:`Symboliser` fits the per-dimension PSD scale constants and the codebook on reference
trajectories only (the human data of a study), then turns any trajectory with the same channel roles
into a symbol sequence on that reference's scale: one symbol per full 16-sample frame.

Channels and rate (:mod:`hcs_gym.similarity.trajectories`, :mod:`hcs_gym.similarity.resample`): every
reference trajectory must have the same roles, which choose the transforms (state -> FFT, command ->
FWT; ``transforms=`` overrides them). The symboliser works at the rate of its references: the
lowest reference rate (longest sample period) when they differ, the others resampled to it; a
trajectory converted later is resampled to that rate, and one with other roles is refused.

Bad input: a piece (one trajectory) with fewer full frames than ``min_frames`` is skipped with a
RuntimeWarning (counted in ``n_skipped_`` for the reference); with ``min_frames=None`` (default) a
piece shorter than one frame raises ValueError naming it, and so does a group none of whose pieces is
left. A reference without variation (one distinct frame: every channel constant, or spectra alike)
raises ValueError: sigma would be 1 for anything.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from hcs_gym.checks import NotFittedError, is_integer
from hcs_gym.similarity.codebook_size import choose_codebook_size
from hcs_gym.similarity.features import (
    check_frame,
    check_transforms,
    n_full_frames,
    psd_features,
    psd_scale,
    scaled_features,
)
from hcs_gym.similarity.resample import resample
from hcs_gym.similarity.trajectories import (
    SampledTrajectory,
    as_sampled,
    check_channels,
    check_sample_period,
    group_members,
    roles_of,
    transforms_of,
)
from hcs_gym.similarity.vq import Codebook, lbg

MAX_CODEBOOK_SIZE = 2**16
"""Bound of the codebook size 2^m: the HMMs' B matrices are n_states x 2^m (the article uses 2^7)."""
CodebookSize = int | str
"""A power of two, or ``"auto"`` (:func:`hcs_gym.similarity.codebook_size.choose_codebook_size`)."""


def check_codebook_size(codebook_size: CodebookSize) -> CodebookSize:
    """A power of two in [1, :data:`MAX_CODEBOOK_SIZE`] (an int) or ``"auto"``, else ValueError."""
    if isinstance(codebook_size, str) and codebook_size == "auto":
        return "auto"
    if not is_integer(codebook_size) or not 1 <= codebook_size <= MAX_CODEBOOK_SIZE:
        raise ValueError(
            f"codebook_size must be a power of two 2^m in [1, 2^16] or 'auto', got {codebook_size!r}"
        )
    if int(codebook_size) & (int(codebook_size) - 1):
        raise ValueError(
            f"codebook_size must be a power of two 2^m in [1, 2^16] or 'auto', got {codebook_size!r}"
        )
    return int(codebook_size)


def check_min_frames(min_frames: int | None) -> int | None:
    """``None`` or a whole number of frames >= 1."""
    if min_frames is None:
        return None
    if isinstance(min_frames, bool) or int(min_frames) != min_frames or min_frames < 1:
        raise ValueError(f"min_frames must be None or an integer >= 1, got {min_frames!r}")
    return int(min_frames)


class Symboliser:
    """Trajectory -> symbols (features.py + vq.py), fitted on reference trajectories (module docstring).

    Args:
        frame: samples per frame k (power of two), frames overlap by k / 2.
        codebook_size: number of LBG codewords 2^m (the symbol alphabet), or ``"auto"``.
        transforms: "fft" or "fwt" per dimension; default from the roles (state -> FFT, command -> FWT).
        random_state: seed for the LBG split directions.
        channels: the role of each column of a bare array (default: only the env's 5-column layout);
            ``transforms`` alone imply roles too (FFT -> state, FWT -> command).
        sample_period_s: the sample period of bare arrays, s (default the env's ``DT_S``, 0.02 s).
        min_frames: skip pieces with fewer full frames (``None``: a piece shorter than one frame raises).

    Fitted attributes: ``channels_``, ``transforms_``, ``sample_period_s_``, ``scale_`` (d,),
    ``codebook_`` (:class:`Codebook`), ``codebook_size_`` (codewords in it: fewer than asked for when
    the reference has fewer distinct frames), ``n_skipped_`` (reference pieces skipped),
    ``codebook_choice_`` (:class:`~hcs_gym.similarity.codebook_size.CodebookChoice` under "auto", else None).
    """

    def __init__(
        self,
        frame: int = 16,
        codebook_size: CodebookSize = 128,
        transforms: Sequence[str] | None = None,
        random_state: int | None = None,
        *,
        channels: Sequence[str] | None = None,
        sample_period_s: float | None = None,
        min_frames: int | None = None,
    ) -> None:
        self.frame = check_frame(frame)
        self.codebook_size = check_codebook_size(codebook_size)
        self.transforms = None if transforms is None else tuple(transforms)
        self.random_state = random_state
        self.channels = None if channels is None else check_channels(channels)
        if self.transforms is not None:
            roles = roles_of(self.transforms)
            if self.channels is not None and len(self.channels) != len(roles):
                raise ValueError(
                    f"channels name {len(self.channels)} columns, transforms {len(self.transforms)}"
                )
        self.sample_period_s = None if sample_period_s is None else check_sample_period(sample_period_s)
        self.min_frames = check_min_frames(min_frames)

    @classmethod
    def from_fitted(
        cls,
        frame: int,
        transforms: Sequence[str],
        scale: np.ndarray,
        codewords: np.ndarray,
        channels: Sequence[str],
        sample_period_s: float,
    ) -> Symboliser:
        """Rebuild a fitted symboliser from stored parts (see :meth:`StochasticSimilarity.from_arrays`)."""
        channels = check_channels(channels, np.shape(scale)[0])
        symboliser = cls(
            frame, codewords.shape[0], transforms, channels=channels, sample_period_s=sample_period_s
        )
        symboliser.channels_ = channels
        symboliser.transforms_ = check_transforms(transforms, scale.shape[0])
        symboliser.sample_period_s_ = check_sample_period(sample_period_s)
        symboliser.scale_ = np.asarray(scale, dtype=np.float64)
        symboliser.codebook_ = Codebook(np.asarray(codewords, dtype=np.float64))
        symboliser.codebook_size_ = symboliser.codebook_.size
        symboliser.n_skipped_ = 0
        return symboliser

    @property
    def n_symbols(self) -> int:
        """Size of the fitted alphabet (the codebook's size)."""
        return self._fitted_codebook().size

    @property
    def n_dims(self) -> int:
        """Dimensionality d of the trajectories the symboliser was fitted on."""
        self._fitted_codebook()
        return int(self.scale_.shape[0])

    def _fitted_codebook(self) -> Codebook:
        if not hasattr(self, "codebook_"):
            raise NotFittedError("this Symboliser is not fitted yet: call fit(reference_trajectories) first")
        return self.codebook_

    # -- trajectories -------------------------------------------------------------------------------

    def bare_channels(self) -> tuple[str, ...] | None:
        """Roles given for bare arrays: ``channels``, else those ``transforms`` imply, else None."""
        if self.channels is not None:
            return self.channels
        return None if self.transforms is None else roles_of(self.transforms)

    def sampled(self, trajectory: Any, name: str = "trajectory") -> SampledTrajectory:
        """``trajectory`` as a checked :class:`SampledTrajectory` at the fitted rate, with fitted roles."""
        self._fitted_codebook()
        width = trajectory.shape[1] if isinstance(trajectory, np.ndarray) and trajectory.ndim == 2 else None
        if width is not None and width != self.n_dims:
            raise ValueError(
                f"{name} has {width} dimensions, the reference it is compared with has {self.n_dims} "
                f"(channels {self.channels_})"
            )
        piece = as_sampled(trajectory, name, self.bare_channels(), self.sample_period_s)
        if piece.channels != self.channels_:
            raise ValueError(
                f"{name} has {len(piece.channels)} dimensions with channels {piece.channels}, the reference "
                f"it is compared with has {self.n_dims} with channels {self.channels_}"
            )
        return resample(piece, self.sample_period_s_)

    def _kept(self, pieces: list[SampledTrajectory], names: list[str], group: str) -> list[int]:
        """Indices of the pieces with enough full frames; warns about (or refuses) the others."""
        needed = 1 if self.min_frames is None else self.min_frames
        short = [i for i, p in enumerate(pieces) if n_full_frames(p.n_steps, self.frame) < needed]
        if short:
            listed = ", ".join(f"{names[i]} ({pieces[i].n_steps} samples)" for i in short[:10])
            listed += f", ... ({len(short)} in all)" if len(short) > 10 else ""
            what = "shorter than one frame" if needed == 1 else f"fewer than {needed} full frames"
            what += f" of {self.frame} samples at {pieces[short[0]].sample_period_s} s"
            if self.min_frames is None:
                raise ValueError(f"{listed}: {what}; pass min_frames=1 to skip such pieces")
            if len(short) == len(pieces):
                raise ValueError(f"{listed}: {what}, no piece of {group} is left")
            warnings.warn(
                f"skipped {len(short)} of {len(pieces)} piece(s) of {group}, {what}: {listed}",
                RuntimeWarning,
                stacklevel=3,
            )
        skipped = set(short)
        return [i for i in range(len(pieces)) if i not in skipped]

    # -- fitting ------------------------------------------------------------------------------------

    def fit(self, reference: Any) -> Symboliser:
        """Fit scale constants and codebook on one reference trajectory, a sequence of them, or named
        groups of them (a mapping name -> trajectories, e.g. each driver's runs)."""
        self.fit_features(reference)
        return self

    def fit_features(self, reference: Any) -> list[np.ndarray]:
        """:meth:`fit`, returning the scaled features of every reference piece kept, in order."""
        named = reference if isinstance(reference, Mapping) else {"reference": reference}
        if not named:
            raise ValueError("the reference holds no groups")
        pieces, names, group_of = [], [], []
        for group, value in named.items():
            for i, member in enumerate(group_members(value, str(group))):
                names.append(f"{group}[{i}]")
                pieces.append(as_sampled(member, names[-1], self.bare_channels(), self.sample_period_s))
                group_of.append(group)
        channels = pieces[0].channels
        for piece, name in zip(pieces, names, strict=True):
            if piece.channels != channels:
                raise ValueError(f"{name} has channels {piece.channels}, {names[0]} has {channels}")
        transforms = transforms_of(channels) if self.transforms is None else self.transforms
        transforms = check_transforms(transforms, len(channels))
        period = max(piece.sample_period_s for piece in pieces)  # the lowest reference rate
        pieces = [resample(piece, period) for piece in pieces]
        kept = self._kept(pieces, names, "the reference")
        first = pieces[kept[0]].values[0]
        if all(np.all(pieces[i].values == first) for i in kept):
            raise ValueError(
                f"the reference has no variation in channels {list(range(len(channels)))} {channels} "
                "(every sample is the same): sigma would be 1 for anything"
            )
        psds = [psd_features(pieces[i].values, transforms, self.frame) for i in kept]
        scale = psd_scale(np.concatenate(psds))
        features = [scaled_features(p, scale) for p in psds]
        vectors = np.concatenate(features)
        if np.all(vectors == vectors[0]):
            raise ValueError(
                "the reference's frames all have the same spectrum (PSDs are blind to sign; one codeword): "
                "sigma would be 1 for anything"
            )
        size, self.codebook_choice_ = self.codebook_size, None
        if size == "auto":
            by_group = [
                np.concatenate([f for f, i in zip(features, kept, strict=True) if group_of[i] == group])
                for group in dict.fromkeys(group_of[i] for i in kept)
            ]
            self.codebook_choice_ = choose_codebook_size(by_group)
            size = self.codebook_choice_.size
        codebook = lbg(vectors, size, random_state=self.random_state)
        self.channels_, self.transforms_, self.sample_period_s_ = channels, transforms, period
        self.scale_, self.codebook_, self.codebook_size_ = scale, codebook, codebook.size
        self.n_skipped_ = len(pieces) - len(kept)
        return features

    # -- converting ---------------------------------------------------------------------------------

    def features(self, trajectory: Any, name: str = "trajectory") -> np.ndarray:
        """Scaled feature vectors (n_frames, d * (frame / 2 + 1)) of one trajectory."""
        piece = self.sampled(trajectory, name)
        return scaled_features(psd_features(piece.values, self.transforms_, self.frame), self.scale_)

    def transform(self, trajectory: Any) -> np.ndarray:
        """Symbol sequence (int64 in [0, n_symbols)) of one trajectory, one symbol per full frame."""
        return self._fitted_codebook().quantise(self.features(trajectory))

    def symbols_of_features(self, features: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Symbols of each piece's feature vectors, concatenated, and each piece's length."""
        codebook = self._fitted_codebook()
        sequences = [codebook.quantise(f) for f in features]
        return np.concatenate(sequences), np.array([s.shape[0] for s in sequences], dtype=np.int64)

    def transform_group(
        self, group: Any, name: str = "trajectories", what: str = ""
    ) -> tuple[np.ndarray, np.ndarray]:
        """Symbols of every trajectory of a group, concatenated, and each one's length (short pieces
        skipped or refused by ``min_frames``); messages name each ``name[i]`` and ``what``."""
        members = group_members(group, name)
        names = [f"{name}[{i}]{what}" for i in range(len(members))]
        pieces = [self.sampled(member, n) for member, n in zip(members, names, strict=True)]
        kept = self._kept(pieces, names, name)
        features = [
            scaled_features(psd_features(pieces[i].values, self.transforms_, self.frame), self.scale_)
            for i in kept
        ]
        return self.symbols_of_features(features)
