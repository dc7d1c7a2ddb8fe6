""" "Did you mean" hints for misspelt keys of a scene file.

Kept apart from the error formatting (``scenes/__init__.py``) so that the
formatter, ``lightcheck check`` and the pytest plugin's scene-folder
collection can all call it. Similarity is :class:`difflib.SequenceMatcher`'s
ratio, ``2 * matches / (len(a) + len(b))``; :data:`CUTOFF` 0.75 accepts
one wrong, missing or doubled letter in a word of four or more
(``camra`` -> ``camera`` 0.91, ``object`` -> ``objects`` 0.92,
``shinyness`` -> ``shininess`` 0.89) and rejects unrelated words
(``notes`` -> ``objects`` 0.5). Two neighbouring letters swapped also get a
hint (``fvo`` -> ``fov``, :func:`closest_key`), and a wrong value of a fixed set
its nearest allowed one (:func:`closest_value`: ``spotlight`` -> ``spot``).
"""

from __future__ import annotations

import difflib
from typing import TYPE_CHECKING, Iterable

if TYPE_CHECKING:
    from pydantic_core import ErrorDetails

#: The least similarity ratio for a hint.
CUTOFF = 0.75


def closest(word: str, choices: Iterable[str], cutoff: float = CUTOFF) -> str | None:
    """The choice most like ``word`` (case-insensitive), or None if none is close enough."""
    by_lower = {c.lower(): c for c in choices}
    match = difflib.get_close_matches(word.lower(), list(by_lower), n=1, cutoff=cutoff)
    return by_lower[match[0]] if match else None


def did_you_mean(word: str, choices: Iterable[str], cutoff: float = CUTOFF) -> str:
    """``" (did you mean 'camera'?)"`` for a near miss, else ``""``: to append to an error."""
    match = closest(word, choices, cutoff)
    return f" (did you mean {match!r}?)" if match is not None and match != word else ""


def known_keys(model) -> list[str]:
    """The keys a pydantic model accepts (its field names and aliases)."""
    keys = []
    for name, info in model.model_fields.items():
        keys.append(name)
        if info.alias:
            keys.append(info.alias)
    return keys


def top_level_keys() -> list[str]:
    """The top-level tables and keys of the scene format."""
    from .schema import Scene

    return known_keys(Scene)


def _models_in(annotation) -> list:
    """The pydantic models an annotation can hold (through Optional, list, dict, unions)."""
    from typing import get_args

    from pydantic import BaseModel

    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    found = []
    for arg in get_args(annotation):
        found += _models_in(arg)
    return found


def keys_at(loc: tuple) -> list[str]:
    """The keys the scene format accepts where the key at ``loc`` (a pydantic error's ``loc``,
    e.g. ``("lights", 0, "point", "colr")``) stands; [] if the path cannot be followed."""
    from .schema import Scene

    models = [Scene]
    for item in loc[:-1]:
        if isinstance(item, int):
            continue
        by_tag = [m for m in models if item in _literal_tags(m)]
        if by_tag:  # the discriminator of a union (lights[i].point)
            models = by_tag
            continue
        fields = [m.model_fields[item] for m in models if item in m.model_fields]
        if fields:
            models = _models_in(fields[0].annotation)
        elif models and Scene not in models:
            continue  # a dict key (materials.clay)
        else:
            return []
        if not models:
            return []
    keys = []
    for m in models:
        keys += [k for k in known_keys(m) if k not in keys]
    return keys


def _literal_tags(model) -> set:
    from typing import get_args

    field = model.model_fields.get("type") or model.model_fields.get("model")
    return set(get_args(field.annotation)) if field is not None else set()


def unknown_key_hint(loc: tuple) -> str:
    """The ``" (did you mean ...?)"`` for the unknown key at the end of ``loc``, else ``""``."""
    if not loc or not isinstance(loc[-1], str):
        return ""
    match = closest_key(loc[-1], keys_at(tuple(loc)))
    return f" (did you mean {match!r}?)" if match is not None and match != loc[-1] else ""


def misspelt_first(errors: list[ErrorDetails]) -> list[ErrorDetails]:
    """Pydantic's errors with the misspelt keys (unknown keys that get a hint) first, the rest in
    their order: ``camra: unknown key (did you mean 'camera'?)`` explains the missing camera."""

    def misspelt(e) -> bool:
        return e["type"] == "extra_forbidden" and bool(unknown_key_hint(tuple(e["loc"])))

    return sorted(errors, key=lambda e: not misspelt(e))


def _one_swap(a: str, b: str) -> bool:
    """``a`` is ``b`` with two neighbouring letters swapped (``fvo`` / ``fov``)."""
    if len(a) != len(b) or a == b:
        return False
    diff = [i for i, (x, y) in enumerate(zip(a, b)) if x != y]
    return len(diff) == 2 and diff[1] == diff[0] + 1 and a[diff[0]] == b[diff[1]] and a[diff[1]] == b[diff[0]]


def closest_key(word: str, choices: Iterable[str]) -> str | None:
    """:func:`closest`, or else a choice that is ``word`` with two neighbouring letters swapped:
    short keys lose too much ratio to one swap (``fvo`` -> ``fov`` is 0.67)."""
    choices = list(choices)
    match = closest(word, choices)
    if match is not None:
        return match
    swapped = [c for c in choices if _one_swap(word.lower(), c.lower())]
    return swapped[0] if swapped else None


def closest_value(word: str, choices: Iterable[str]) -> str | None:
    """The allowed value a wrong one most likely meant: one it contains or that contains it
    (``spotlight`` -> ``spot``, ``point_light`` -> ``point``), else :func:`closest_key` at a
    ratio of 0.6 (``sphear`` -> ``sphere``)."""
    choices = list(choices)
    low = word.lower()
    inside = [c for c in choices if len(c) >= 3 and (c.lower() in low or low in c.lower())]
    if len(inside) == 1:
        return inside[0]
    return closest(word, choices, cutoff=0.6) or closest_key(word, choices)


#: What an array key wants, by its name (others: 3 numbers [x, y, z]).
ARRAYS = {
    "resolution": (2, "[width, height], two integers"),
    "rotate": (4, "[x, y, z, degrees], an axis and an angle"),
    "color": (3, "[r, g, b]"),
    "kd": (3, "[r, g, b]"),
    "ks": (3, "[r, g, b]"),
    "ka": (3, "[r, g, b]"),
    "matrix": (4, "of 4 numbers per row (4 rows)"),
}


def array_wanted(name: str) -> tuple[int, str]:
    """(length, ``"[x, y, z]"``-like wording) of the array key ``name``."""
    return ARRAYS.get(name, (3, "[x, y, z]"))
