"""Which runs of an accuracy-cost study are the same run. A scene's identity is its values without
its name and description and without the keys left at their schema default (so that a key added to
the schema later, at its default, leaves earlier runs the same runs), the slice width resolved; its
short hash names the run directory, so an interrupted study resumes. Leaving out the analysis-only
keys too (:data:`tubedem.scene.ANALYSIS_ONLY_KEYS`) gives the identity of the LIGGGHTS simulation
alone: points that differ only in their analysis share its timings.
"""
from __future__ import annotations

import hashlib
import json

from tubedem.scene import ANALYSIS_ONLY_KEYS, REQUIRED, SCHEMA


def scene_identity(values: dict, simulation_only: bool = False) -> dict:
    """The values that make a run (``values`` as ``Scene.values``); with ``simulation_only`` the
    analysis-only keys are left out too: equal identities, same LIGGGHTS runs."""
    defaults = {k.path: k.default for k in SCHEMA if k.default is not REQUIRED}
    v = dict(values)
    if not v.get("output.slice_width_m"):
        v["output.slice_width_m"] = v["bed.particle_diameter_m"]
    drop = {"scene.name", "scene.description", *(ANALYSIS_ONLY_KEYS if simulation_only else ())}
    return {k: x for k, x in sorted(v.items()) if k not in drop and not (k in defaults and x == defaults[k])}


def identity_key(values: dict, simulation_only: bool = False) -> str:
    """A short hash of :func:`scene_identity`: equal keys give the same run."""
    blob = json.dumps(scene_identity(values, simulation_only), sort_keys=True, default=repr)
    return hashlib.sha1(blob.encode()).hexdigest()[:16]


def scene_key(scene, simulation_only: bool = False) -> str:
    """:func:`identity_key` of a validated scene."""
    return identity_key(scene.values, simulation_only)
