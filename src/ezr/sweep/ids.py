"""A sweep walk's id: a hash of the whole configuration it resolves to and its perturbation.

See :mod:`ezr.sweep.spec`: a rerun skips the ids already done, and a walk named two ways
is one walk.
"""

from __future__ import annotations

import functools
import hashlib
import json
from collections.abc import Mapping
from typing import Any

from ezr.config_file import config_from_dict
from ezr.errors import ConfigError

__all__ = ["walk_id"]


def walk_id(config: Mapping[str, Any], perturb: Mapping[str, Any]) -> str:
    """The id of the walk ``config`` and ``perturb`` set (16 hex digits).

    The hash is of the full configuration ``config`` resolves to; a configuration that
    is invalid (its walk a row with its error) is hashed as given.
    """
    try:
        key = json.dumps(config, sort_keys=True)
    except (TypeError, ValueError):  # not plain data: resolved each time
        resolved = _resolve(config)
    else:
        resolved = _resolved(key)
    text = json.dumps({"config": resolved, "perturb": perturb}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _resolve(config: Mapping[str, Any]) -> Mapping[str, Any]:
    try:
        return config_from_dict(config).to_dict()
    except ConfigError:
        return {"invalid": config}


@functools.lru_cache(maxsize=4096)
def _resolved(config_json: str) -> Mapping[str, Any]:
    """:func:`_resolve` of a configuration given as JSON, kept for the walks that share it.

    The walks of a perturbation axis share their configuration: resolving (and checking)
    it once makes expanding such a sweep many times faster. Read only.
    """
    return _resolve(json.loads(config_json))
