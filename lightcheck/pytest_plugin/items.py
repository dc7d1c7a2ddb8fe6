"""The scene-folder mode (``--lightcheck-scenes DIR``): one item per scene file, and how a
lightcheck failure reads."""

from __future__ import annotations

from pathlib import Path

import pytest

from .engine import engine, ensure_variant
from .stash import plugin_of


def looks_like_scene(path: Path) -> bool:
    """A scene file or an asset in a scene folder (``lightcheck.scenes.discover``'s rule,
    imported when a file is collected: the plugin's start-up imports nothing of lightcheck's)."""
    from lightcheck.scenes.discover import looks_like_scene_or_asset

    return looks_like_scene_or_asset(path)


class LightcheckFailure(Exception):
    """A lightcheck case failed; ``str()`` is its message (with ``every``: every renderer's
    case of the test, the failing first, each naming its renderer and verdict)."""

    def __init__(self, case, summary: Path | None = None, every=()):
        self.case = case
        text = "\n".join(c.message() for c in (every or (case,)))
        if summary is not None:
            text += f"\n  summary of the failures: {summary}"
        super().__init__(text)


class SceneRefused(Exception):
    """The scene file breaks the format; ``str()`` is the one-line error (file: key: reason)."""


class SceneFile(pytest.File):
    def collect(self):
        yield SceneItem.from_parent(self, name=self.path.stem)


class SceneItem(pytest.Item):
    """One scene file: its local render against its reference, thresholds from its [expect]."""

    def runtest(self):
        state = plugin_of(self.config)
        ensure_variant(self.config)
        cases = engine().regression.scene_cases(
            self.path, state.options(), name=self.path.name, only=state.renderer
        )
        refused = [p for c in cases for p in c.problems if p.kind == p.SCENE_REFUSED]
        if refused:
            raise SceneRefused(refused[0].text)
        root = Path(self.config.rootpath)
        try:
            label = str(self.path.with_suffix("").relative_to(root))
        except ValueError:
            label = self.path.stem
        cases = state.finish_all(cases, label, self.nodeid, update_scene=True, ztest=state.ztest)
        fail_if_any(cases, state, raise_it=True)

    def repr_failure(self, excinfo, style=None):
        if isinstance(excinfo.value, (LightcheckFailure, SceneRefused)):
            return str(excinfo.value)
        if type(excinfo.value).__name__ == "RuntimeSetupError":  # lightcheck.scenes.runtime's
            return f"lightcheck: {excinfo.value}"
        return super().repr_failure(excinfo, style=style)

    def reportinfo(self):
        return self.path, None, f"lightcheck scene {self.path.name}"


def fail_if_any(cases, state, raise_it: bool = False) -> None:
    """Fail the test if any renderer's case failed: one message with every renderer's verdict."""
    failing = [c for c in cases if not c.passed]
    if not failing:
        return
    # the failing first (pytest's short summary shows the first line), then the rest
    error = LightcheckFailure(failing[0], state.summary_path, every=failing + [c for c in cases if c.passed])
    if raise_it:
        raise error
    pytest.fail(str(error), pytrace=False)
