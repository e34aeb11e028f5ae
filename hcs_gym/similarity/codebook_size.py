"""The codebook size ``codebook_size="auto"`` chooses (:class:`hcs_gym.similarity.Symboliser`).

Rule: the largest power of two no greater than ``min(max_size, distinct frames)``, where the distinct
frames are the distinct scaled feature vectors of all reference groups together - the article's 128
codewords whenever the reference has at least 128 distinct frames, never more codewords than frames
to place them on.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

DEFAULT_MAX_SIZE = 128
"""The article's codebook size, the most ``"auto"`` chooses."""


def choose_codebook_size(
    features_by_group: Sequence[np.ndarray],
    *,
    max_size: int = DEFAULT_MAX_SIZE,
    random_state: int | None = None,
) -> int:
    """A power of two for the LBG codebook (module docstring).

    Args:
        features_by_group: the scaled (n_i, D) feature vectors of each reference group (a named group of
            a similarity matrix, or one reference trajectory), in order.
        max_size: the most codewords to choose.
        random_state: seed of any random choice the rule makes (this one makes none).
    """
    del random_state  # the rule is deterministic
    if not features_by_group:
        raise ValueError("choose_codebook_size needs the features of at least one reference group")
    vectors = np.concatenate([np.asarray(f, dtype=np.float64) for f in features_by_group])
    if vectors.ndim != 2 or vectors.shape[0] == 0:
        raise ValueError(f"reference features must be non-empty (n, D) arrays, got shape {vectors.shape}")
    limit = min(int(max_size), np.unique(vectors, axis=0).shape[0])
    return 1 << (limit.bit_length() - 1)
