"""How a command changes its scene: the preset, ``--set`` overrides, the resolution and spp.

One definition for the CLI (``--preset``, ``--set``, ``--resolution``, ``--spp``) and the
Python API (``preset=``, ``overrides=``, ``resolution=``, ``spp=``): the same validation and
the same one-line errors, raised as :class:`InputError` (a ``ValueError``), which names the
option the way its caller spells it (``--spp 0: must be >= 1`` on the command line,
``spp=0: must be >= 1`` in Python).
"""

from __future__ import annotations

from pathlib import Path

from lightcheck import scenes


class InputError(ValueError):
    """Bad user input; the message is the one line to print."""


def spelled(option: str, value, cli: bool) -> str:
    """``--spp 0`` (the command line) or ``spp=0`` (Python)."""
    return f"--{option} {value}" if cli else f"{option.replace('-', '_')}={value!r}"


def parse_resolution(value, cli: bool = True) -> list[int]:
    """``"256x144"`` (or, from Python, ``(256, 144)``) as ``[256, 144]``, each at least 1."""
    try:
        if isinstance(value, str):
            w, h = (int(x) for x in value.lower().split("x"))
        else:
            w, h = value
            if isinstance(w, bool) or isinstance(h, bool) or int(w) != w or int(h) != h:
                raise ValueError
            w, h = int(w), int(h)
    except (ValueError, TypeError):
        raise InputError(
            f"{spelled('resolution', value, cli)}: expected WIDTHxHEIGHT, "
            f"e.g. {'256x144' if cli else repr('256x144') + ' or (256, 144)'}"
        ) from None
    if w < 1 or h < 1:
        raise InputError(f"{spelled('resolution', value, cli)}: width and height must be >= 1")
    return [w, h]


def positive(value, option: str, cli: bool = True) -> int:
    """An integer count of at least 1 (``spp``)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise InputError(f"{spelled(option, value, cli)}: must be a whole number >= 1")
    if value < 1:
        raise InputError(f"{spelled(option, value, cli)}: must be >= 1")
    return value


def apply(
    scene,
    *,
    name: str,
    preset: str | None = None,
    overrides=(),
    resolution=None,
    spp: int | None = None,
    renderer: str = "local",
    base_dir: Path | None = None,
    cli: bool = True,
):
    """``scene`` with the preset, the overrides (``"key=value"`` strings or a mapping), the
    resolution and (for the local model and GLSL) ``camera.spp`` applied, each validated
    again; ``spp`` is checked against the sample limit whoever renders (for the reference it
    is the reference's spp, which the caller passes on). A relative path in an override is
    relative to ``base_dir`` (the scene file's folder), like the file's own paths."""
    if preset is not None:
        if preset not in scenes.schema.PRESET_NAMES:
            raise InputError(
                f"{spelled('preset', preset, cli)}: unknown preset; known: "
                f"{', '.join(scenes.schema.PRESET_NAMES)}"
            )
        # the whole table replaced: it means the current format's preset
        scene = scene.model_copy(update={"local": scenes.schema.Local(preset=preset)}).as_written(
            scenes.schema.FORMAT
        )
    if isinstance(overrides, dict):
        pairs = dict(overrides)
    else:
        pairs = dict(scenes.parse_override(a) for a in overrides or ())
    if pairs:
        scene = scenes.with_overrides(
            scene, pairs, name=f"{name} ({'--set' if cli else 'overrides'})", base_dir=base_dir
        )
    if resolution is not None:
        scene = scenes.with_overrides(
            scene,
            {"camera.resolution": parse_resolution(resolution, cli)},
            name=f"{name} ({'--' if cli else ''}resolution)",
        )
    if spp is not None:
        positive(spp, "spp", cli)
        width, height = scene.camera.resolution
        scenes.limits.check_samples(f"{name}: ", width, height, spp, "--spp" if cli else "spp")
        if renderer != "reference":
            scene = scenes.with_overrides(
                scene, {"camera.spp": spp}, name=f"{name} ({'--' if cli else ''}spp)"
            )
    return scene
