"""The Python API (``lightcheck.load``, ``render``, ``compare``, ``ablate``, ``report``).

The README's examples are run as written, in a fresh interpreter (no Mitsuba
variant set before, as a user's script starts), in a folder holding a small
copy of the library scene they name (64x48 pixels, 2 spp: seconds, not minutes).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def readme_api_examples() -> list[str]:
    """The ```python blocks of the README's "The Python API" section, in order."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## The Python API", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


def small_copy(scene: str, folder: Path) -> Path:
    """The library scene ``scene`` at 64x48 and 2 spp under ``folder/scenes/``."""
    text = (ROOT / scene).read_text(encoding="utf-8")
    text = re.sub(r"resolution = \[\d+, \d+\]", "resolution = [64, 48]", text, count=1)
    text = re.sub(r"\nspp = \d+", "\nspp = 2", text, count=1)
    path = folder / scene
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def test_the_readme_has_one_example_per_function():
    code = "\n".join(readme_api_examples())
    for name in ("load", "render", "compare", "ablate", "report"):
        assert f"lightcheck.{name}(" in code, name


@pytest.mark.slow
def test_the_readme_examples_run(tmp_path):
    small_copy("scenes/diffuse_sphere.toml", tmp_path)
    blocks = readme_api_examples()
    script = "\n".join(
        [
            "import sys",
            *blocks,
            # what the examples promise, checked
            "assert 'mitsuba' in sys.modules and __import__('mitsuba').variant() == 'llvm_ad_rgb'",
            "assert local.dtype.name == 'float32' and local.shape == (48, 64, 3)",
            "assert result.metrics is not None and result.local_info.timing is not None",
            "assert ladder.rungs[0].name == 'physical' and ladder.rungs[-1].name == 'classic'",
            "assert summary.index.is_file() and summary.index.name == 'index.html'",
            "print('API-OK')",
        ]
    )
    proc = subprocess.run(
        [sys.executable, "-c", script],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        env=dict(os.environ, LIGHTCHECK_CACHE=str(tmp_path / "cache")),
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "API-OK" in proc.stdout
    assert "SSIM" in proc.stdout and "physical" in proc.stdout


def test_import_is_cheap_and_sets_no_variant():
    code = textwrap.dedent("""
        import sys
        import lightcheck
        assert callable(lightcheck.load) and callable(lightcheck.render)
        assert "mitsuba" not in sys.modules and "drjit" not in sys.modules, sorted(sys.modules)
        print("ok")
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and "ok" in proc.stdout, proc.stderr


def test_the_modules_named_like_functions_stay_modules_and_are_callable():
    import lightcheck
    import lightcheck.ablate
    import lightcheck.compare
    from lightcheck import report

    assert callable(lightcheck.compare) and hasattr(lightcheck.compare, "summary_lines")
    assert callable(lightcheck.ablate) and hasattr(lightcheck.ablate, "ladder")
    assert callable(report) and hasattr(report, "build") and report is lightcheck.report


def test_a_variant_set_by_the_program_is_kept(tmp_path):
    """The project's own choice wins; one the renderers cannot run on is refused in one line."""
    scene = small_copy("scenes/diffuse_sphere.toml", tmp_path)
    code = textwrap.dedent(f"""
        import mitsuba as mi
        import lightcheck
        from lightcheck.scenes.runtime import RuntimeSetupError
        mi.set_variant("scalar_rgb")
        try:
            lightcheck.render({str(scene)!r})
        except RuntimeSetupError as exc:
            print("refused:", exc)
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "refused: variant 'scalar_rgb': scalar variants are not supported" in proc.stdout


def test_a_bad_scene_is_the_one_line_scene_error(tmp_path):
    import lightcheck
    from lightcheck import scenes

    bad = tmp_path / "bad.toml"
    bad.write_text('title = "x"\n[camra]\n')
    with pytest.raises(
        scenes.SceneError,
        match=r"bad.toml:2:2: camra: unknown key "
        r"\(did you mean 'camera'\?\)",
    ):
        lightcheck.load(bad)
