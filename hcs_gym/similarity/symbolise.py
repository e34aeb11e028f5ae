"""Signal-to-symbol conversion: PSD features, reference scaling and an LBG codebook, fitted once.

:class:`Symboliser` fits the per-dimension PSD scale constants and the codebook on reference
trajectories only (the human data of a study), then turns any trajectory of the same dimensionality
into a symbol sequence on that reference's scale: one symbol per full 16-sample frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import pairwise
from typing import TYPE_CHECKING, Any

import numpy as np

from hcs_gym.checks import NotFittedError
from hcs_gym.similarity.codebook_size import choose_codebook_size
from hcs_gym.similarity.features import (
    check_frame,
    check_transforms,
    default_transforms,
    psd_features,
    psd_scale,
    scaled_features,
)
from hcs_gym.similarity.trajectories import as_trajectory, as_trajectory_group
from hcs_gym.similarity.vq import Codebook, lbg

if TYPE_CHECKING:
    from hcs_gym.similarity.measure import HMMSettings


class Symboliser:
    """Trajectory -> symbols (features.py + vq.py), fitted on reference trajectories.

    Args:
        frame: samples per frame k (power of two), frames overlap by k / 2.
        codebook_size: number of LBG codewords 2^m (the symbol alphabet), or ``"auto"``: chosen from
            the reference groups at fit time (:mod:`hcs_gym.similarity.codebook_size`).
        transforms: "fft" or "fwt" per dimension; default FFT for the first 3 (states), FWT for the rest.
        random_state: seed for the LBG split directions.

    Fitted attributes: ``transforms_``, ``scale_`` (d,), ``codebook_`` (:class:`Codebook`),
    ``codebook_choice_`` (:class:`CodebookChoice` under ``"auto"``, else None).
    """

    def __init__(
        self,
        frame: int = 16,
        codebook_size: int | str = 128,
        transforms: Sequence[str] | None = None,
        random_state: int | None = None,
    ) -> None:
        self.frame = check_frame(frame)
        self.codebook_size = codebook_size
        self.transforms = None if transforms is None else tuple(transforms)
        self.random_state = random_state

    @classmethod
    def from_fitted(
        cls, frame: int, transforms: Sequence[str], scale: np.ndarray, codewords: np.ndarray
    ) -> Symboliser:
        """Rebuild a fitted symboliser from stored parts (see :meth:`StochasticSimilarity.from_arrays`)."""
        symboliser = cls(frame=frame, codebook_size=codewords.shape[0], transforms=transforms)
        symboliser.transforms_ = check_transforms(transforms, scale.shape[0])
        symboliser.scale_ = np.asarray(scale, dtype=np.float64)
        symboliser.codebook_ = Codebook(np.asarray(codewords, dtype=np.float64))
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

    def fit(
        self,
        reference: Any,
        *,
        group_sizes: Sequence[int] | None = None,
        hmm_settings: HMMSettings | None = None,
    ) -> Symboliser:
        """Fit scale constants and codebook on one reference trajectory or a sequence of them.

        ``group_sizes`` (trajectories per reference group, in order; default one group) and
        ``hmm_settings`` (required) serve ``codebook_size="auto"``.
        """
        trajectories = as_trajectory_group(reference, "reference")
        n_dims = trajectories[0].shape[1]
        for i, trajectory in enumerate(trajectories):
            if trajectory.shape[1] != n_dims:
                raise ValueError(
                    f"reference[{i}] has {trajectory.shape[1]} dimensions, reference[0] has {n_dims}"
                )
        transforms = default_transforms(n_dims) if self.transforms is None else self.transforms
        self.transforms_ = check_transforms(transforms, n_dims)
        psds = [psd_features(t, self.transforms_, self.frame) for t in trajectories]
        self.scale_ = psd_scale(np.concatenate(psds))
        pieces = [scaled_features(p, self.scale_) for p in psds]
        size, self.codebook_choice_ = self.codebook_size, None
        if size == "auto":
            if hmm_settings is None:
                raise ValueError('codebook_size="auto" needs the HMM settings of the measure (hmm_settings)')
            bounds = np.cumsum([0, *(group_sizes or [len(pieces)])])
            if bounds[-1] != len(pieces):
                raise ValueError(f"group_sizes {list(group_sizes or [])} do not add up to {len(pieces)} runs")
            groups = [pieces[a:b] for a, b in pairwise(bounds)]
            seed = 0 if self.random_state is None else int(self.random_state)
            self.codebook_choice_ = choose_codebook_size(groups, hmm_settings=hmm_settings, random_state=seed)
            size = self.codebook_choice_.size
        self.codebook_ = lbg(np.concatenate(pieces), size, random_state=self.random_state)
        return self

    def features(self, trajectory: Any) -> np.ndarray:
        """Scaled feature vectors (n_frames, d * (frame / 2 + 1)) of one trajectory."""
        self._fitted_codebook()
        array = as_trajectory(trajectory)
        if array.shape[1] != self.scale_.shape[0]:
            raise ValueError(
                f"trajectory has {array.shape[1]} dimensions, the reference it is compared with has "
                f"{self.scale_.shape[0]}"
            )
        return scaled_features(psd_features(array, self.transforms_, self.frame), self.scale_)

    def transform(self, trajectory: Any) -> np.ndarray:
        """Symbol sequence (int64 in [0, n_symbols)) of one trajectory, one symbol per full frame."""
        return self._fitted_codebook().quantise(self.features(trajectory))

    def transform_group(self, group: Any, name: str = "trajectories") -> tuple[np.ndarray, np.ndarray]:
        """Symbols of every trajectory of a group, concatenated, and each one's length."""
        sequences = []
        for i, trajectory in enumerate(as_trajectory_group(group, name)):
            try:
                sequences.append(self.transform(trajectory))
            except ValueError as error:
                raise ValueError(f"{name}[{i}]: {error}") from None
        return np.concatenate(sequences), np.array([s.shape[0] for s in sequences], dtype=np.int64)
