"""What one Adam step of a fit costs (lightcheck.runs.fit, docs/fitting.md "What a step costs").

``Fitter`` casts the camera rays and runs the world-space vertex stage once, not per step, and
spreads its fitted values to a vertex-stage kernel's width in one ``_Spread``: the loss and
gradient must equal, to the last bit, those of a step that rebuilds everything as the
renderer's frame does (rays cast again, every value read at width 1); and the step's kernels
must not grow with the number of parameters (a Gouraud rung with six materials: 63 values).
"""

from __future__ import annotations

from collections import Counter

import drjit as dr
import numpy as np
import pytest

from lightcheck import localmodel, scenes
from lightcheck.localmodel import frame as frame_module
from lightcheck.runs import fit


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    threads = dr.thread_count()
    dr.set_thread_count(1)  # the reductions' order, as Fitter.run(deterministic=True)
    yield
    dr.set_thread_count(threads)


def small(name: str, width: int = 32):
    scene = scenes.load(scenes.library()[0].parent / name)
    w, h = scene.camera.resolution
    return scenes.with_overrides(scene, {"camera.resolution": [width, round(width * h / w)], "camera.spp": 2})


class _Rebuilt(fit._FitFrame):
    """The fit's frame with nothing kept between steps: the world-space vertices computed
    again and every fitted value read at width 1 (the renderer's frame's vertex stage)."""

    def world_vertices(self):
        return frame_module.Frame.world_vertices(self)

    def lit(self, lighting, positions, normals, width):
        return frame_module.Frame.lit(self, lighting, positions, normals, width)


def rebuilt_gradient(fitter: fit.Fitter, values: dict) -> tuple[float, dict]:
    """``Fitter.gradient`` with the step rebuilt from scratch (the rays cast again)."""
    vals = {k: type(v)(dr.detach(v)) for k, v in values.items()}
    for v in vals.values():
        dr.enable_grad(v)
    fitter._bind(vals)
    f = fitter.frame
    frame = _Rebuilt(f.traced, f.arrays, f.stage, values=f.values)
    frame.prepare()
    image = fit._pixel_means(frame.shade_pixels(frame.intersect(fitter.rays)), fitter.spp)
    diff = fitter._encode(image) - fitter.target
    loss = dr.sum(dr.squared_norm(diff) * fitter.weight) * (1.0 / fitter.norm)
    dr.backward(loss)
    return float(loss[0]), {k: np.array(dr.grad(v), dtype=np.float64).ravel() for k, v in vals.items()}


def moved(fitter: fit.Fitter, step: int) -> dict:
    """The as-given values moved a little (a different point per ``step``)."""
    out = {}
    for p, (key, v) in zip(fitter.parameters, fitter.initial().items()):
        x = np.array(v, dtype=np.float32).ravel() + np.float32(0.03 * (step + 1))
        if p.kind in ("kd", "ks", "ka"):
            x = np.clip(x, 0.0, 1.0)
        out[key] = type(v)(*(float(c) for c in x))
    return out


def target_for(scene) -> np.ndarray:
    """A target the as-given rungs do not meet: the physical render, darker towards the right."""
    image = localmodel.Renderer(scene, localmodel.PRESETS["physical"]).render()
    return image * np.linspace(1.0, 0.6, image.shape[1], dtype=np.float32)[None, :, None]


LADDERS = {
    # Gouraud (classic, six materials: 63 values), Phong (physical), flat, all three in one scene
    "specular_spheres.toml": ("classic", "physical", "flat shading"),
    "shading_modes.toml": ("classic",),
}


@pytest.mark.parametrize("name, rung", [(name, rung) for name, rungs in LADDERS.items() for rung in rungs])
def test_a_step_equals_one_rebuilt_from_scratch(name, rung):
    scene = small(name)
    ladder = {n: (s, c) for n, s, c in fit.rungs(scene)}
    s, config = ladder[rung]
    fitter = fit.Fitter(s, config, target_for(scene))
    for step in range(2):  # two points: nothing that depends on the values is kept
        values = moved(fitter, step)
        loss, grads = fitter.gradient(values)
        want_loss, want = rebuilt_gradient(fitter, values)
        assert loss == want_loss and loss > 0
        assert any(np.any(g != 0) for g in grads.values())
        for key, g in grads.items():
            assert np.array_equal(g, want[key]), key


def test_a_steps_kernels_do_not_grow_with_the_parameters():
    """The classic rung of six materials (63 values): the vertex stage's forward and backward
    are a kernel each (they were 65), and the samples' two (they were four: the rays cast three
    times forward and once more backward)."""
    scene = small("specular_spheres.toml")
    s, config = {n: (s, c) for n, s, c in fit.rungs(scene)}["classic"]
    fitter = fit.Fitter(s, config, target_for(scene))
    assert sum(len(np.ravel(p.given)) for p in fitter.parameters) == 63
    vertices = dr.width(fitter.frame.arrays.positions)
    samples = dr.width(fitter.rays.o)
    values = moved(fitter, 0)
    fitter.gradient(values)  # compiled once
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        dr.kernel_history()
        fitter.gradient(values)
        history = dr.kernel_history()
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, False)
    jit = Counter(k["size"] for k in history if k["type"] == dr.KernelType.JIT and k["size"] > 1)
    assert jit[vertices] <= 2, jit
    assert jit[samples] <= 2, jit
    assert sum(jit.values()) <= 8, jit  # and the pixels' means and the loss
