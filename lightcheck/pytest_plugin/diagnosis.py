"""``--lightcheck-diagnose``: a failing case's text says which material parameters its image
looks like it used (:func:`lightcheck.fit.diagnose`, the fit ``compare --diagnose`` prints)."""

from __future__ import annotations

from pathlib import Path

from lightcheck.store.result import Comparison

from .engine import engine

#: How each diagnosis line starts in a failure's text (a note: ``note: diagnosis of ...``).
HEAD = "diagnosis of {what}: "


def _image_to_diagnose(c: Comparison):
    """(image, what it is): the image under test where another renderer made it (GLSL, an
    image passed in), the failing golden where the local model's render fails its golden
    (the local render is the scene's own model: nothing to diagnose), else (None, why)."""
    if c.renderer not in (None, "local"):
        return c.local, "the image under test"
    check = c.golden
    if check is not None and not check.passed and Path(check.path).is_file():
        return engine().storage.read_image(check.path, "golden"), f"the golden {Path(check.path).name}"
    return None, "the local model's own render: no other parameters to find"


def with_diagnosis(c: Comparison) -> Comparison:
    """``c`` with the diagnosis of its failing image appended to its notes (each a line of
    the failure text); a case without a scene (``lightcheck_compare`` of two images) or whose
    image does not have the scene's size is left as it is, with a note saying why."""
    if c.scene is None or c.local is None:
        return c.but(notes=c.notes + ("--lightcheck-diagnose: no scene to fit (two images compared)",))
    image, what = _image_to_diagnose(c)
    if image is None:
        return c.but(notes=c.notes + (f"--lightcheck-diagnose: {what}",))
    width, height = c.scene.camera.resolution
    if image.shape[:2] != (height, width):
        return c.but(
            notes=c.notes
            + (
                f"--lightcheck-diagnose: {what} is {image.shape[1]}x"
                f"{image.shape[0]}, the scene {width}x{height}: not fitted",
            )
        )
    from lightcheck.runs import fit  # the engine's side: Dr.Jit's fit, imported only here

    try:
        result = fit.diagnose(c.scene, image[..., :3])
    except fit.FitError as exc:
        return c.but(notes=c.notes + (f"--lightcheck-diagnose: {exc}",))
    return c.but(notes=c.notes + tuple(HEAD.format(what=what) + line for line in result.lines))
