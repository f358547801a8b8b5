"""A scene as text: the dotted-key edits and the TOML writing that sweeps and studies make of a scene.

A scene file is TOML with one table per section (tubedem.scene). A sweep or a study edits a scene's
dictionary with :func:`set_key` and writes it back with :func:`toml_text`; each of their points is
then read through :func:`tubedem.scene.from_dict`, so a value the schema refuses is refused before
anything runs. The packing seeds of a point's repeats are the scene's seed plus multiples of
``SEED_STEP`` (LIGGGHTS moves each to the next prime, which keeps them distinct).
"""
from __future__ import annotations

import json

__all__ = ["SEED_STEP", "set_key", "toml_text"]

SEED_STEP = 1000            # seeds of a point: base, base + 1000, ... (next_prime keeps them distinct)


def set_key(d: dict, path: str, value) -> None:
    """Write ``value`` at the dotted scene key ``path`` (``"section.name"``) of a TOML dictionary."""
    section, name = path.split(".")
    d.setdefault(section, {})[name] = value


def toml_text(d: dict) -> str:
    """A scene dictionary as TOML (tables of str, bool, int and float values)."""
    out = []
    for section, body in d.items():
        out.append(f"[{section}]")
        for name, value in body.items():
            if isinstance(value, bool):
                text = "true" if value else "false"
            elif isinstance(value, str):
                text = json.dumps(value)
            else:
                text = repr(value)
            out.append(f"{name} = {text}")
        out.append("")
    return "\n".join(out)
