"""Save and load a fitted :class:`~hcs_gym.similarity.measure.StochasticSimilarity` without pickle.

One ``.npz`` file (``numpy.savez``, read with ``allow_pickle=False``): the numeric parts as arrays and
the settings as a JSON string, with ``format_version``. It holds the reference's scaling, codebook,
fitted HMM and symbols (small integers), so a loaded object scores exactly like the saved one.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from hcs_gym.similarity.hmm import DiscreteHMM, HMMFit
from hcs_gym.similarity.symbolise import Symboliser

if TYPE_CHECKING:
    from hcs_gym.similarity.measure import StochasticSimilarity

FORMAT_VERSION = 1
KIND = "hcs_gym.similarity.StochasticSimilarity"
_ARRAYS = (
    "scale",
    "codewords",
    "startprob",
    "transmat",
    "emissionprob",
    "reference_symbols",
    "reference_lengths",
)


def save_similarity(similarity: StochasticSimilarity, path: str | Path) -> Path:
    """Write a fitted similarity to ``path`` (``.npz`` appended if missing); returns the path written."""
    similarity._check_fitted()
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    path.parent.mkdir(parents=True, exist_ok=True)
    symboliser, fit = similarity.symboliser_, similarity.reference_fit_
    header = {
        "kind": KIND,
        "format_version": FORMAT_VERSION,
        "frame": symboliser.frame,
        "codebook_size": similarity.codebook_size,
        "transforms": list(symboliser.transforms_),
        "settings": similarity.settings_.to_dict(),
        "random_state": similarity.random_state,
        "fit": {
            "log_likelihood": fit.log_likelihood,
            "n_iter": fit.n_iter,
            "converged": fit.converged,
            "restart": fit.restart,
        },
    }
    np.savez(
        path,
        header=np.array(json.dumps(header)),
        scale=symboliser.scale_,
        codewords=symboliser.codebook_.codewords,
        startprob=fit.model.startprob,
        transmat=fit.model.transmat,
        emissionprob=fit.model.emissionprob,
        reference_symbols=similarity.reference_symbols_[0],
        reference_lengths=similarity.reference_symbols_[1],
    )
    return path


def load_similarity(path: str | Path) -> StochasticSimilarity:
    """Read a file written by :func:`save_similarity`; a wrong or damaged file raises ValueError naming it."""
    from hcs_gym.similarity.measure import HMMSettings, StochasticSimilarity

    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as archive:
            contents = {key: archive[key] for key in archive.files}
        header = json.loads(str(contents["header"])) if "header" in contents else None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as error:  # JSONDecodeError is a ValueError
        raise ValueError(f"{path}: cannot read a saved StochasticSimilarity ({error})") from None
    missing = [key for key in ("header", *_ARRAYS) if key not in contents]
    if missing:
        raise ValueError(f"{path}: not a saved StochasticSimilarity (missing {missing})")
    arrays = {key: contents[key] for key in _ARRAYS}
    if not isinstance(header, dict) or header.get("kind") != KIND:
        raise ValueError(f"{path}: not a saved StochasticSimilarity (kind {header.get('kind')!r})")
    version = header.get("format_version")
    if version != FORMAT_VERSION:
        raise ValueError(f"{path}: format_version {version!r}, this hcs-gym reads version {FORMAT_VERSION}")
    try:
        settings = HMMSettings(**header["settings"])
        similarity = StochasticSimilarity(
            frame=header["frame"],
            codebook_size=header["codebook_size"],
            n_states=settings.n_states,
            eps=settings.eps,
            transforms=header["transforms"],
            tol=settings.tol,
            max_iter=settings.max_iter,
            n_restarts=settings.n_restarts,
            n_jobs=settings.n_jobs,
            random_state=header["random_state"],
        )
        symboliser = Symboliser.from_fitted(
            header["frame"], header["transforms"], arrays["scale"], arrays["codewords"]
        )
        model = DiscreteHMM(arrays["startprob"], arrays["transmat"], arrays["emissionprob"])
        fit = HMMFit(model, **header["fit"])
        group = (arrays["reference_symbols"].astype(np.int64), arrays["reference_lengths"].astype(np.int64))
        similarity._set_reference(symboliser, settings, group, fit)
    except (KeyError, TypeError, ValueError) as error:
        raise ValueError(f"{path}: damaged StochasticSimilarity file ({error})") from None
    return similarity
