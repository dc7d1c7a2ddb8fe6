"""Only what the scene calls for is traced into the kernel (docs/physics.md, "Only what the scene
calls for"): Dr.Jit's kernel history counts the operations of the pixel kernel.

The pixel kernel is the one ``mi.render`` launches over every sample: its size is
width * height * spp (the vertex stage runs over vertices, the film's develop over
width * height * channels; sizes are chosen so they cannot coincide). Every render runs
once before it is measured (operation counts do not depend on compilation, but the first
frame may also run one-off set-up kernels).
"""

from __future__ import annotations

import drjit as dr
import pytest

from lightcheck import localmodel
from lightcheck.figures.timing import kernel_operations
from local_helpers import physical

W, H, SPP = 40, 24, 2

SCENE = """
title = "kernel size"
[camera]
eye = [0.0, 2.0, 5.0]
target = [0.0, 0.3, 0.0]
fov = 45.0
resolution = [40, 24]
spp = 2
[ambient]
color = [0.05, 0.05, 0.05]

[materials.a]
model = "phong"
kd = [0.6, 0.3, 0.2]
ks = [{ks_a}, {ks_a}, {ks_a}]
shininess = 20.0

[materials.b]
model = "{model_b}"
kd = [0.2, 0.5, 0.3]
ks = [{ks_b}, {ks_b}, {ks_b}]
shininess = 40.0

[[objects]]
shape = "sphere"
detail = 12
material = "a"
translate = [-0.8, 0.8, 0.0]

[[objects]]
shape = "sphere"
detail = 12
material = "b"
translate = [0.9, 0.6, 0.2]
scale = [0.6, 0.6, 0.6]

[[objects]]
shape = "plane"
material = "a"
scale = [3.0, 1.0, 3.0]

[[lights]]
type = "directional"
direction = [-0.3, -1.0, -0.4]
color = [0.5, 0.5, 0.5]

[[lights]]
{second}
[local]
preset = "physical"
"""

POINT = 'type = "point"\nposition = [1.5, 2.0, 1.5]\ncolor = [3.0, 3.0, 3.0]'
SPOT = (
    'type = "spot"\nposition = [1.5, 2.0, 1.5]\ntarget = [0.0, 0.0, 0.0]\ncutoff = 35.0\n'
    "color = [3.0, 3.0, 3.0]"
)

COUNTS: dict[str, int] = {}
OTHER: dict[str, int] = {}  # the operations of every other kernel of the frame


def pixel_operations(
    scene_from, name, config=None, ks_a=0.3, ks_b=0.3, model_b="phong", second=POINT, text=None
):
    scene = scene_from(text or SCENE.format(ks_a=ks_a, ks_b=ks_b, model_b=model_b, second=second))
    renderer = localmodel.Renderer(scene, config=config or physical())
    renderer.render()  # compile (and any one-off set-up)
    image, kernels = kernel_operations(renderer.render)
    assert image.shape == (H, W, 3) and image.max() > 0
    pixel = [k for k in kernels if k["size"] == W * H * SPP]
    assert pixel, kernels
    count = sum(k["operation_count"] for k in pixel)
    COUNTS[name] = count
    OTHER[name] = sum(k["operation_count"] for k in kernels) - count
    return count


def test_diffuse_only_is_smaller_than_specular(scene_from):
    diffuse = pixel_operations(scene_from, "diffuse", ks_a=0.0, ks_b=0.0)
    specular = pixel_operations(scene_from, "diffuse+specular")
    assert diffuse < specular, (diffuse, specular)


def test_no_spot_code_without_spot_lights(scene_from):
    point = pixel_operations(scene_from, "point")
    spot = pixel_operations(scene_from, "spot", second=SPOT)
    assert point < spot, (point, spot)


def test_no_blinn_phong_code_in_phong_only_scene(scene_from):
    phong = pixel_operations(scene_from, "phong only")
    mixed = pixel_operations(scene_from, "phong + blinn-phong", model_b="blinn-phong")
    assert phong < mixed, (phong, mixed)
    # and the other way round: a Blinn-Phong-only scene carries no Phong lobe either
    blinn_only = pixel_operations(scene_from, "blinn-phong only", ks_a=0.0, model_b="blinn-phong")
    assert blinn_only < mixed


@pytest.mark.parametrize("shading", ["phong", "gouraud", "flat"])
def test_shadow_rays_only_when_asked(scene_from, shading):
    off = pixel_operations(scene_from, f"shadows off ({shading})", physical(shading=shading))
    on = pixel_operations(scene_from, f"shadows on ({shading})", physical(shading=shading, shadows=True))
    if shading == "phong":
        assert off < on, (off, on)
    else:
        # flat / Gouraud light faces / vertices in kernels of their own: shadow rays are cast
        # there, and the pixel kernel only interpolates (or gathers) the result
        assert off == on, (off, on)
        other_off, other_on = OTHER[f"shadows off ({shading})"], OTHER[f"shadows on ({shading})"]
        assert other_off < other_on, (other_off, other_on)


# --- the ambient term and the mistakes: each switch traces only what it needs -------------


def vertex_operations(scene_from, config):
    """Operations of the vertex-stage kernels (those over the scene's vertex count)."""
    scene = scene_from(SCENE.format(ks_a=0.3, ks_b=0.3, model_b="phong", second=POINT))
    renderer = localmodel.Renderer(scene, config=config)
    renderer.render()
    vertices = dr.width(renderer.frame.arrays.positions)
    assert vertices not in (W * H * SPP, W * H * 3, W * H * 4)
    _, kernels = kernel_operations(renderer.render)
    return sum(k["operation_count"] for k in kernels if k["size"] == vertices)


def test_one_sided_test_only_when_asked(scene_from):
    on = pixel_operations(scene_from, "one-sided", physical(one_sided=True))
    off = pixel_operations(scene_from, "two-sided", physical(one_sided=False))
    assert off < on, (off, on)


def test_albedo_table_only_with_ambient_and_specular(scene_from):
    constant = pixel_operations(scene_from, "ambient Ka*Ia", physical(ambient="constant"))
    albedo = pixel_operations(scene_from, "ambient albedo", physical(ambient="albedo"))
    assert constant < albedo, (constant, albedo)
    # diffuse-only: the albedo ambient is Kd*Ia, no table lookup (two-sided, so that the
    # albedo ambient's own one-sided select is not traced either)
    diffuse_constant = pixel_operations(
        scene_from, "diffuse, Ka*Ia", physical(ambient="constant", one_sided=False), ks_a=0.0, ks_b=0.0
    )
    diffuse_albedo = pixel_operations(
        scene_from, "diffuse, albedo", physical(ambient="albedo", one_sided=False), ks_a=0.0, ks_b=0.0
    )
    assert diffuse_albedo == diffuse_constant, (diffuse_albedo, diffuse_constant)


def test_no_fragment_renormalization_is_smaller(scene_from):
    on = pixel_operations(scene_from, "renormalize fragment", physical())
    off = pixel_operations(scene_from, "no fragment renormalization", physical(renormalize_fragment=False))
    assert off < on, (off, on)


def test_vertex_stage_traces_only_its_normal_transform(scene_from):
    full = vertex_operations(scene_from, physical())
    model = vertex_operations(scene_from, physical(normal_matrix="model"))
    no_renorm = vertex_operations(scene_from, physical(renormalize_vertex=False))
    mixed = vertex_operations(scene_from, physical(spaces="mixed"))
    COUNTS.update(
        {
            "vertex stage": full,
            "vertex stage, N = M n": model,
            "vertex stage, no renormalization": no_renorm,
            "vertex stage, object-space N": mixed,
        }
    )
    OTHER.update(
        {
            k: 0
            for k in (
                "vertex stage",
                "vertex stage, N = M n",
                "vertex stage, no renormalization",
                "vertex stage, object-space N",
            )
        }
    )
    assert mixed < model < full and no_renorm < full, (full, model, no_renorm, mixed)


def test_per_vertex_l_and_v_only_with_interpolate_all(scene_from):
    """interpolate = "all" adds a kernel over vertices (unit L, V per vertex) and no per-pixel
    light vector; "normal" has neither that kernel nor interpolated L, V."""
    normal = vertex_operations(scene_from, physical())
    per_vertex = vertex_operations(scene_from, physical(interpolate="all"))
    assert per_vertex > normal, (per_vertex, normal)


# --- gltf materials: the microfacet BRDF is traced only where a scene has one ---------------

GLTF_B = '[materials.b]\nmodel = "gltf"\nbase_color = [0.2, 0.5, 0.3]\nmetallic = 0.3\nroughness = 0.4\n'


def _with_material_b(text: str, table: str) -> str:
    start = text.index("[materials.b]")
    return text[:start] + table + "\n" + text[text.index("[[objects]]", start) :]


def test_microfacet_code_only_with_gltf_materials(scene_from):
    from lightcheck import scenes

    phong_text = SCENE.format(ks_a=0.3, ks_b=0.3, model_b="blinn-phong", second=POINT)
    phong = pixel_operations(scene_from, "blinn-phong (no gltf)", text=phong_text)
    # a gltf material that no object uses traces nothing
    unused = phong_text.replace(
        "[[objects]]", '[materials.unused]\nmodel = "gltf"\nbase_color = [0.5, 0.5, 0.5]\n\n[[objects]]', 1
    )
    assert pixel_operations(scene_from, "blinn-phong + unused gltf", text=unused) == phong
    gltf_text = _with_material_b(phong_text, GLTF_B)
    gltf = pixel_operations(scene_from, "phong + gltf", text=gltf_text)
    assert gltf != phong
    # classic's mapping: the same kernel as the mapped Blinn-Phong material written by hand
    mapped = scenes.loads(gltf_text).materials["b"].classic()
    by_hand = _with_material_b(
        phong_text,
        (
            f'[materials.b]\nmodel = "blinn-phong"\nkd = {list(mapped.kd)}\nks = {list(mapped.ks)}\n'
            f"shininess = {mapped.shininess!r}\n"
        ),
    )
    assert pixel_operations(
        scene_from, "gltf mapped", physical(microfacet="blinn-phong"), text=gltf_text
    ) == pixel_operations(scene_from, "its Blinn-Phong by hand", text=by_hand)


def test_texture_code_only_with_textures(scene_from, tmp_path):
    """A base-colour texture is traced only where an object's material has one: an unused
    textured material changes nothing, a textured one on the plane adds the lookup."""
    import numpy as np
    from PIL import Image

    image = tmp_path / "albedo.png"
    Image.fromarray(np.arange(4 * 4 * 3, dtype=np.uint8).reshape(4, 4, 3) * 5).save(image)
    gltf_text = _with_material_b(SCENE.format(ks_a=0.3, ks_b=0.3, model_b="phong", second=POINT), GLTF_B)
    gltf = pixel_operations(scene_from, "gltf (no texture)", text=gltf_text)
    textured = GLTF_B.replace("[materials.b]", "[materials.t]") + f'base_color_texture = "{image}"\n'
    unused = gltf_text.replace("[[objects]]", textured + "\n[[objects]]", 1)
    assert pixel_operations(scene_from, "gltf + unused texture", text=unused) == gltf
    on_plane = unused.replace('shape = "plane"\nmaterial = "a"', 'shape = "plane"\nmaterial = "t"')
    assert on_plane != unused
    assert pixel_operations(scene_from, "gltf + textured plane", text=on_plane) > gltf


# --- values are kernel parameters: a new value reuses the compiled kernels ------------------


@pytest.mark.parametrize("preset", ["physical", "classic"])
def test_a_new_value_reuses_the_compiled_kernels(scene_from, preset):
    """Shininesses (whole numbers and, once one is fractional, any), Kd, Ks, Ka, the ambient, a
    light's colour, position and cone and the eye enter the kernels as parameters
    (``numerics.param``): a render with new values compiles nothing (Dr.Jit's kernel history
    says every kernel was in its memory cache, not compiled nor read from its disk cache),
    and its image is what rendering the new scene from the start gives."""
    from lightcheck import scenes
    from lightcheck.figures.timing import kernel_history
    from lightcheck.scenes import stage as stage_module

    text = SCENE.format(ks_a=0.3, ks_b=0.3, model_b="blinn-phong", second=SPOT)
    base = scenes.with_overrides(scene_from(text), {"local.preset": preset})

    def compiled(changes):
        scene = scenes.with_overrides(base, changes)
        stage = stage_module.load(scene)  # a camera change is a new stage (Mitsuba's own parameters)
        with kernel_history() as kernels:
            image = localmodel.Renderer(scene, config=localmodel.resolve(scene.local), stage=stage).render()
        return [k for k in kernels if not k["cache_hit"] or k["cache_disk"]], image

    compiled({})
    compiled({"materials.a.shininess": 20.5})  # exp2(s log2 x): a kernel of its own, once
    compiled({"materials.a.ka": [0.3, 0.0, 0.3]})  # Ka apart from Kd: one of its own, once
    changes = [
        {"materials.a.shininess": 21.0, "materials.b.shininess": 90.0},
        {"materials.a.shininess": 33.0},
        {"materials.a.shininess": 7.25},
        {"materials.a.shininess": 3.5, "materials.b.shininess": 61.75},
        {"materials.a.kd": [0.1, 0.7, 0.2], "materials.b.ks": [0.5, 0.1, 0.1]},
        {"materials.a.ka": [0.2, 0.1, 0.0]},
        {"ambient.color": [0.1, 0.02, 0.3]},
        {"lights.0.color": [0.9, 0.1, 0.2], "lights.0.direction": [0.4, -1.0, 0.1]},
        {"lights.1.position": [-1.0, 2.5, 2.0], "lights.1.cutoff": 25.0, "lights.1.color": [1.0, 4.0, 2.0]},
        {"camera.eye": [0.5, 2.5, 4.5]},
    ]
    for change in changes:
        misses, image = compiled(change)
        assert misses == [], (change, [(k["size"], k["operation_count"]) for k in misses])
        assert image.max() > 0
    # the same values as literals would have given: a scene that starts at them renders the same
    last = scenes.with_overrides(base, changes[-1])
    stage = stage_module.load(last)
    fresh = localmodel.Renderer(last, config=localmodel.resolve(last.local), stage=stage).render()
    assert (fresh == image).all()


def test_a_new_material_value_reuses_the_references_kernels(scene_from):
    """The reference's own BSDFs take their values as kernel parameters too (``dr.opaque``,
    as Mitsuba's textures take theirs): a Phong or Blinn-Phong shininess, a glTF material's
    metallic, roughness and ior, a Kd or base colour compile nothing new. As literals each
    value compiled its own kernels (docs/benchmarks.md, "The fifth pass (seventh round)", "A
    new machine compiles every kernel": test_bsdfs.py alone compiled 643 kernels in 8.7 s,
    then 236 in 3.6 s)."""
    import gc

    from lightcheck import reference, scenes
    from lightcheck.figures.timing import kernel_history

    gltf = 'model = "gltf"\nbase_color = [0.9, 0.6, 0.5]\nmetallic = 1.0\nroughness = 0.35\n'
    text = SCENE.format(ks_a=0.3, ks_b=0.3, model_b="blinn-phong", second=SPOT)
    text = text.replace(
        'model = "phong"\nkd = [0.6, 0.3, 0.2]\nks = [0.3, 0.3, 0.3]\nshininess = 20.0\n', gltf
    )
    base = scene_from(text)
    assert base.materials["a"].model == "gltf" and base.materials["b"].model == "blinn-phong"

    def compiled(changes):
        scene = scenes.with_overrides(base, changes)
        # Mitsuba's call into the BSDFs is compiled for the instances alive in its registry:
        # with an earlier scene's BSDFs still held (a cycle not yet collected, here or by an
        # earlier test in this process) the new ones take other ids, and the kernel is another
        gc.collect()
        with kernel_history() as kernels:
            image = reference.Renderer(scene, spp=4).render()
        assert image.max() > 0
        return [k for k in kernels if not k["cache_hit"] or k["cache_disk"]]

    compiled({})
    for change in (
        {"materials.b.shininess": 90.0},
        {"materials.b.shininess": 7.25},
        {"materials.a.roughness": 0.8},
        {"materials.a.metallic": 0.2, "materials.a.roughness": 0.05},
        {"materials.a.ior": 1.33},
        {"materials.b.kd": [0.1, 0.6, 0.2], "materials.a.base_color": [0.2, 0.3, 0.9]},
    ):
        misses = compiled(change)
        assert misses == [], (change, [(k["size"], k["operation_count"]) for k in misses])
