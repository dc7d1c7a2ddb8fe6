"""Property tests (Hypothesis) over the hard-case parameters and random valid scenes.

- the guarded numerics: safe_pow, safe_normalize, the spot falloff, the normal transform;
- the reference BSDFs: finite eval / pdf / sample weights, pdf > 0 wherever eval > 0;
- random scenes (16 x 12 pixels, 1 sample): both renderers give finite, non-negative
  pixels; the local model stays within its analytic bound (stress_helpers.local_bound);
  a tiny change of a light or material parameter changes the image a little, away from
  the documented discontinuities (kept out of that property: the hard spot cone, narrow
  smooth ramps, shininess below 1 where x^s is steep at 0, the classic specular's N.L gate).

Examples are derandomized (reproducible) and few, so the file runs in well under a
minute; ``LIGHTCHECK_HYPOTHESIS_SCALE=10`` multiplies the example counts for a deeper run.
"""

from __future__ import annotations

import math
import os
from dataclasses import replace

import drjit as dr
import mitsuba as mi
import numpy as np
from hypothesis import HealthCheck, Phase, assume, example, given, settings
from hypothesis import strategies as st

from lightcheck import localmodel, reference
from lightcheck.localmodel.config import PRESETS
from lightcheck.localmodel.lights import hard_spot_falloff, smooth_spot_falloff
from lightcheck.localmodel.normals import normal_matrix, transform_normal
from lightcheck.localmodel.numerics import safe_normalize, safe_pow
from lightcheck.reference import bsdfs
from stress_helpers import finite_nonnegative, local_bound, nearest_distance, scene_of

SCALE = float(os.environ.get("LIGHTCHECK_HYPOTHESIS_SCALE", "1"))


def examples(n, shrink=True):
    """Hypothesis settings: n examples (times LIGHTCHECK_HYPOTHESIS_SCALE), reproducible.

    Rendering properties do not shrink a failure (each try compiles kernels: minutes);
    their report prints the failing scene instead.
    """
    phases = list(Phase) if shrink else [p for p in Phase if p != Phase.shrink]
    return settings(
        max_examples=max(1, int(n * SCALE)),
        deadline=None,
        derandomize=True,
        database=None,
        phases=phases,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
    )


def f32(x):
    return np.asarray(x, np.float32)


# --- numerics -----------------------------------------------------------------------------

unit_interval = st.floats(0.0, 1.0, width=32)
shininess = st.one_of(
    st.sampled_from([0.0, 1e-6, 1.0, 2.0, 1e4, 65536.0, 1e6]), st.floats(0.0, 1e6, width=32)
)


@examples(60)
@given(xs=st.lists(unit_interval, min_size=1, max_size=64), s=shininess, const=st.booleans())
def test_safe_pow_is_finite_bounded_and_monotone(xs, s, const):
    x = mi.Float(f32(xs + [0.0, 1.0]))
    exponent = s if const else mi.Float(s)
    p = np.array(safe_pow(x, exponent), np.float64)
    assert np.all(np.isfinite(p)) and np.all(p >= 0) and np.all(p <= 1)
    assert p[-2] == 0.0 and p[-1] == 1.0
    order = np.argsort(f32(xs + [0.0, 1.0]), kind="stable")
    assert np.all(np.diff(p[order]) >= -1e-6)  # monotone in x


components = st.one_of(
    st.sampled_from([0.0, -0.0, 1e-45, 1e-38, 1e-30, 1e-20, 1.0, 1e20, 3e38, -3e38]),
    st.floats(float(np.float32(-1e30)), float(np.float32(1e30)), width=32),
)


@examples(60)
@given(v=st.lists(st.tuples(components, components, components), min_size=1, max_size=32))
def test_safe_normalize_is_unit_or_the_fallback(v):
    a = f32(v)
    out = np.array(safe_normalize(mi.Vector3f(np.ascontiguousarray(a.T)), mi.Vector3f(0.0, 0.0, 7.0))).T
    assert np.all(np.isfinite(out))
    fallback = np.all(out == [0.0, 0.0, 7.0], axis=1)
    length = np.linalg.norm(out.astype(np.float64), axis=1)
    assert np.all(fallback | (np.abs(length - 1) < 1e-6))
    nonzero = np.abs(a.astype(np.float64)).max(axis=1) > 1e-29
    assert not np.any(fallback & nonzero)  # only (near-)zero falls back
    assert np.all(np.einsum("ij,ij->i", out[~fallback], a[~fallback].astype(np.float64)) >= 0)


@examples(60)
@given(
    cutoff=st.floats(1e-3, 90.0),
    frac=st.one_of(st.just(1.0), st.floats(0.0, 1.0)),
    thetas=st.lists(st.floats(0.0, 180.0), min_size=1, max_size=64),
)
def test_spot_falloff_is_in_zero_one_and_monotone(cutoff, frac, thetas):
    beam = cutoff * frac
    theta = np.sort(np.asarray(thetas))
    cos = mi.Float(f32(np.cos(np.radians(theta))))
    for f in (np.array(smooth_spot_falloff(cos, cutoff, beam)), np.array(hard_spot_falloff(cos, cutoff))):
        assert np.all(np.isfinite(f)) and f.min() >= 0 and f.max() <= 1
        assert np.all(np.diff(f) <= 1e-6)  # falls off with the angle


matrix_entries = st.one_of(
    st.sampled_from([0.0, 1e-7, -1e-7, 1e3, -1e3, 1.0, -1.0]), st.floats(-10.0, 10.0, width=32)
)


@examples(60)
@given(
    m=st.lists(matrix_entries, min_size=9, max_size=9),
    normals=st.lists(
        st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)), min_size=1, max_size=16
    ),
)
def test_normal_transform_is_unit_finite_and_perpendicular(m, normals):
    a = f32(m).reshape(3, 3)
    n = np.asarray(normals, np.float64)
    assume(np.all(np.linalg.norm(n, axis=1) > 1e-3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    am = mi.Matrix3f(a)
    out = np.array(transform_normal(normal_matrix(am), am, mi.Vector3f(f32(n).T.copy()))).T
    assert np.all(np.isfinite(out))
    assert np.abs(np.linalg.norm(out.astype(np.float64), axis=1) - 1).max() < 1e-5
    a64 = a.astype(np.float64)
    if np.linalg.cond(a64) < 1e3:
        # tangents t with n.t = 0 map to A t, and the normal stays perpendicular to them
        t = np.cross(n, [0.3, -0.5, 0.8])
        keep = np.linalg.norm(t, axis=1) > 1e-2
        at = t[keep] @ a64.T
        at /= np.linalg.norm(at, axis=1, keepdims=True)
        assert np.abs(np.einsum("ij,ij->i", out[keep], at)).max() < 1e-4
        # and points the way (A^T)^-1 n does: outward stays outward, mirrors included
        assert np.all(np.einsum("ij,ij->i", out, n @ np.linalg.inv(a64)) > 0)


# --- the reference BSDFs ------------------------------------------------------------------


@examples(40)
@example(model="phong", kd=2.220446049250313e-16, ks=1.0, s=0.0, cos_i=0.5, seed=0)  # 1 - p_s = 0
@given(
    model=st.sampled_from(["phong", "blinn-phong"]),
    kd=unit_interval,
    ks=unit_interval,
    s=shininess,
    cos_i=st.one_of(st.sampled_from([1.0, 1e-7, 0.0, -1e-7, 1e-3]), st.floats(-1.0, 1.0)),
    seed=st.integers(0, 1000),
)
def test_bsdf_is_finite_and_its_pdf_covers_its_eval(model, kd, ks, s, cos_i, seed):
    bsdfs.register()
    b = mi.load_dict(bsdfs.bsdf_dict(model, [kd, 0.5 * kd, kd], [ks] * 3, s))
    n = 2048
    si = dr.zeros(mi.SurfaceInteraction3f, n)
    si.wi = mi.Vector3f(math.sqrt(max(0.0, 1 - cos_i * cos_i)), 0.0, cos_i)
    rng = mi.PCG32(size=n, initstate=seed)
    ctx = mi.BSDFContext()
    bs, w = b.sample(ctx, si, rng.next_float32(), mi.Point2f(rng.next_float32(), rng.next_float32()))
    w = np.array(w)
    assert np.all(np.isfinite(w)) and np.all(w >= 0)
    assert w.max() <= (kd + ks) * (2.0 if model == "phong" else 8.0) * 1.001 + 1e-6
    # eval and pdf at the sampled directions, the lobe's peaks and random directions
    d = np.random.default_rng(seed).normal(size=(3, n))
    d /= np.linalg.norm(d, axis=0)
    wi = np.array([math.sqrt(max(0.0, 1 - cos_i * cos_i)), 0.0, cos_i])
    peaks = np.array([[-wi[0], -wi[1], wi[2]], [0.0, 0.0, 1.0]]).T
    for wo in (np.array(bs.wo), d, peaks):
        si_k = dr.zeros(mi.SurfaceInteraction3f, wo.shape[1])
        si_k.wi = mi.Vector3f(*map(float, wi))
        v, p = b.eval_pdf(ctx, si_k, mi.Vector3f(f32(wo)))
        v, p = np.array(v), np.array(p)
        assert np.all(np.isfinite(v)) and np.all(np.isfinite(p)) and np.all(v >= 0) and np.all(p >= 0)
        assert np.all(p[np.any(v > 0, axis=0)] > 0)


# --- random valid scenes ------------------------------------------------------------------


def _vec(lo, hi):
    return st.tuples(*[st.floats(lo, hi, width=32)] * 3)


def _nonzero_vec():
    return _vec(-1.0, 1.0).filter(lambda v: max(abs(x) for x in v) > 0.05)


colour = st.tuples(*[st.one_of(st.just(0.0), st.floats(0.0, 1.0))] * 3)
light_colour = st.one_of(
    st.tuples(*[st.floats(0.0, 5.0)] * 3), st.just((0.0, 0.0, 0.0)), st.just((1e6, 1e6, 1e6))
)
scale_component = st.one_of(st.floats(0.2, 2.0), st.floats(-2.0, -0.2), st.sampled_from([1e-7, 0.0, 1e3]))


@st.composite
def materials(draw):
    s = draw(st.one_of(st.sampled_from([0.0, 1e-6, 1.0, 20.0, 1e4, 1e6]), st.floats(0.0, 200.0)))
    return {
        "model": draw(st.sampled_from(["phong", "blinn-phong"])),
        "kd": list(draw(colour)),
        "ks": list(draw(colour)),
        "shininess": s,
    }


@st.composite
def objects(draw, n_materials):
    obj = {
        "shape": draw(st.sampled_from(["sphere", "cube", "plane", "torus", "cylinder"])),
        "material": f"m{draw(st.integers(0, n_materials - 1))}",
        "translate": list(draw(_vec(-1.5, 1.5))),
        "scale": [draw(scale_component) for _ in range(3)],
        "shading": draw(st.sampled_from(["flat", "gouraud", "phong"])),
    }
    if obj["shape"] != "cube":
        obj["detail"] = draw(st.integers(4, 12)) if obj["shape"] != "plane" else draw(st.integers(1, 4))
    if draw(st.booleans()):
        obj["rotate"] = [*draw(_nonzero_vec()), draw(st.floats(-180.0, 180.0))]
    return obj


@st.composite
def lights(draw, allow_area=True):
    kind = draw(st.sampled_from(["directional", "point", "spot"] + (["area"] if allow_area else [])))
    light = {"type": kind, "color": list(draw(light_colour))}
    if kind == "directional":
        light["direction"] = list(draw(_nonzero_vec()))
        return light
    light["position"] = list(draw(_vec(-4.0, 4.0)))
    if kind == "spot":
        light["target"] = [p + t for p, t in zip(light["position"], draw(_nonzero_vec()))]
        light["cutoff"] = draw(st.one_of(st.sampled_from([90.0, 0.5, 1e-3]), st.floats(1.0, 89.0)))
        light["beam"] = light["cutoff"] * draw(st.one_of(st.just(1.0), st.floats(0.0, 1.0)))
    if kind == "area":
        light["radius"] = draw(st.floats(0.05, 0.5))
    return light


@st.composite
def random_scenes(draw, allow_area=True, indirect=True):
    n_mat = draw(st.integers(1, 2))
    elevation, azimuth = draw(st.floats(-1.0, 1.0)), draw(st.floats(0.0, 6.28))
    r = draw(st.floats(4.0, 8.0))
    eye = [
        r * math.cos(elevation) * math.sin(azimuth),
        r * math.sin(elevation),
        r * math.cos(elevation) * math.cos(azimuth),
    ]
    data = {
        "title": "random",
        "camera": {
            "eye": eye,
            "target": [0.0, 0.0, 0.0],
            "fov": draw(st.floats(30.0, 60.0)),
            "resolution": [16, 12],
            "spp": 1,
        },
        "ambient": {
            "color": list(draw(st.one_of(st.just((0.0, 0.0, 0.0)), st.tuples(*[st.floats(0.0, 0.2)] * 3))))
        },
        "materials": {f"m{i}": draw(materials()) for i in range(n_mat)},
        "objects": draw(st.lists(objects(n_mat), min_size=1, max_size=3)),
        "lights": draw(st.lists(lights(allow_area), min_size=1, max_size=3)),
        "effects": {
            "shadows": draw(st.booleans()),
            "indirect": draw(st.booleans()) if indirect else False,
            "max_depth": 2,
        },
    }
    return scene_of(data)


@st.composite
def configs(draw):
    config = PRESETS[draw(st.sampled_from(["classic", "physical", "naive"]))]
    for key, values in (
        ("shading", ["flat", "gouraud", "phong"]),
        ("specular", ["classic", "normalized"]),
        ("attenuation", ["none", "inverse-square"]),
        ("spot", ["hard", "smooth"]),
        ("clamp", [False, True]),
        ("ambient", ["constant", "albedo"]),
        ("one_sided", [False, True]),
        ("renormalize_vertex", [False, True]),
        ("renormalize_fragment", [False, True]),
        ("spaces", ["world", "mixed"]),
        ("normal_matrix", ["inverse-transpose", "model"]),
        ("interpolate", ["normal", "all"]),
        ("shadows", [False, True]),
    ):
        if draw(st.integers(0, 3)) == 0:
            config = replace(config, **{key: draw(st.sampled_from(values))})
    return config


@examples(30, shrink=False)
@given(scene=random_scenes(), config=configs())
def test_local_model_is_finite_and_within_its_bound(scene, config):
    image = localmodel.Renderer(scene, config=config).render()
    assert finite_nonnegative(image)
    bound = local_bound(scene, config)
    assert np.all(image.reshape(-1, 3) <= bound * (1 + 1e-5) + 1e-6), (image.max(axis=(0, 1)), bound)


@examples(20, shrink=False)
@given(scene=random_scenes())
def test_reference_is_finite(scene):
    image = reference.Renderer(scene, spp=1).render()
    assert finite_nonnegative(image)


# --- continuity --------------------------------------------------------------------------

EPS = 1e-5


@st.composite
def perturbations(draw):
    """A scene without the documented discontinuities, and one of its parameters nudged."""
    scene = draw(random_scenes(allow_area=False, indirect=False))
    data = scene.model_dump(exclude_none=True)
    for m in data["materials"].values():
        m["shininess"] = draw(st.floats(1.0, 200.0))  # x^s steep at 0 for s < 1
    for light in data["lights"]:
        if light["type"] == "spot":  # ramps at least 2 degrees wide
            light["cutoff"] = draw(st.floats(5.0, 90.0))
            light["beam"] = draw(st.floats(0.0, light["cutoff"] - 2.0))
        if light["type"] == "point" or light["type"] == "spot":
            assume(nearest_distance(scene_of(data), light["position"]) > 0.3)
    base = scene_of(data)
    which = draw(st.sampled_from(["light", "material", "ambient"]))
    if which == "light":
        j = draw(st.integers(0, len(data["lights"]) - 1))
        light = data["lights"][j]
        key = draw(
            st.sampled_from(
                [k for k in ("color", "direction", "position", "target", "cutoff", "beam") if k in light]
            )
        )
        if key == "color":  # linear: a relative change
            light[key] = [x * (1 + EPS * draw(st.floats(0.0, 1.0))) for x in light[key]]
        elif isinstance(light[key], (list, tuple)):
            light[key] = [x + EPS * draw(st.floats(-1.0, 1.0)) for x in light[key]]
        else:  # a cone angle: down, unless that leaves its range (a beam of 0 goes up)
            light[key] = light[key] - EPS if light[key] >= EPS else light[key] + EPS
    elif which == "material":
        m = data["materials"][draw(st.sampled_from(sorted(data["materials"])))]
        key = draw(st.sampled_from(["kd", "ks", "shininess"]))
        if key == "shininess":
            m[key] = m[key] * (1 + EPS)
        else:
            m[key] = [min(1.0, x * (1 + EPS)) for x in m[key]]
    else:
        data["ambient"]["color"] = [x * (1 + EPS) for x in data["ambient"]["color"]]
    return base, scene_of(data)


@examples(25, shrink=False)
@given(pair=perturbations(), shading=st.sampled_from(["flat", "gouraud", "phong"]), shadows=st.booleans())
def test_tiny_perturbations_change_the_image_a_little(pair, shading, shadows):
    """With the smooth cone and the normalized specular (continuous across N.L = 0), a
    change of 1e-5 (relative for colours and reflectances, in scene units and degrees for
    positions, directions and cone angles, lights >= 0.3 from every surface) moves no
    pixel by more than 1e-3 of the image's analytic bound."""
    base, nudged = pair
    config = replace(PRESETS["physical"], shading=shading, shadows=shadows)
    overrides = [dict(obj.model_dump(exclude_none=True), shading=shading) for obj in base.objects]
    base = scene_of({**base.model_dump(exclude_none=True), "objects": overrides})
    nudged = scene_of({**nudged.model_dump(exclude_none=True), "objects": overrides})
    a = localmodel.Renderer(base, config=config).render()
    b = localmodel.Renderer(nudged, config=config).render()
    bound = float(max(local_bound(base, config).max(), local_bound(nudged, config).max(), 1e-6))
    assert np.abs(a - b).max() <= 1e-3 * bound, (np.abs(a - b).max(), bound)
