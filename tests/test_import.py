"""Assets as scenes (issue 21, docs/import.md): glTF and OBJ + MTL in, on assets the suite writes."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from asset_helpers import Doc, cube_arrays, triangle
from lightcheck import scenes
from lightcheck.cli import main
from lightcheck.scenes import importers


def _single(imp):
    ((name, (p, n, f)),) = imp.meshes.items()
    return p, n, f


def _triangle_doc(index_dtype=np.uint32, **node):
    doc = Doc()
    p, n, f = triangle()
    pa, na = doc.accessor(p), doc.accessor(n)
    ia = doc.accessor(f.reshape(-1).astype(index_dtype))
    doc.mesh({"POSITION": pa, "NORMAL": na}, indices=ia)
    doc.node(mesh=0, **node)
    return doc


# --- accessors, buffers, containers ---------------------------------------------------------------


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.uint32])
def test_index_types(tmp_path, dtype):
    imp = importers.import_asset(_triangle_doc(dtype).save(tmp_path / "t.gltf"))
    p, n, f = _single(imp)
    np.testing.assert_array_equal(f, [[0, 1, 2]])
    np.testing.assert_allclose(p, triangle()[0])


@pytest.mark.parametrize("pad", [0, 8])
def test_interleaved_and_strided(tmp_path, pad):
    doc = Doc()
    p, n, f = cube_arrays()
    pa, na = doc.interleaved(p, n, pad=pad)
    doc.mesh({"POSITION": pa, "NORMAL": na}, indices=doc.accessor(f.reshape(-1).astype(np.uint16)))
    doc.node(mesh=0)
    got_p, got_n, got_f = _single(importers.import_asset(doc.save(tmp_path / "c.gltf")))
    np.testing.assert_allclose(got_p, p)
    np.testing.assert_allclose(got_n, n, atol=1e-7)
    np.testing.assert_array_equal(got_f, f)


@pytest.mark.parametrize("how", ["data", "bin", "glb"])
def test_data_uri_external_and_glb_agree(tmp_path, how):
    doc = _triangle_doc()
    imp = importers.import_asset(doc.save(tmp_path / ("t.glb" if how == "glb" else "t.gltf"), how))
    p, _, f = _single(imp)
    np.testing.assert_allclose(p, triangle()[0])
    assert imp.importer == "pygltflib"


def test_normalized_texcoords_colours_and_flat_normals(tmp_path):
    doc = Doc()
    p, _, f = triangle()
    uv = doc.accessor(np.array([[0, 0], [65535, 0], [0, 65535]], np.uint16), normalized=True)
    col = doc.accessor(np.array([[255, 0, 0, 255]] * 3, np.uint8), normalized=True)
    doc.mesh({"POSITION": doc.accessor(p), "TEXCOORD_0": uv, "COLOR_0": col})  # no NORMAL, no indices
    doc.node(mesh=0, scale=[1.0, 1.0, 2.0])
    imp = importers.import_asset(doc.save(tmp_path / "t.gltf"))
    _, n, f = _single(imp)
    np.testing.assert_allclose(n, [[0, 0, 1]] * 3, atol=1e-12)  # flat: the face's normal
    assert any("vertex colours" in u for u in imp.unsupported)


def test_triangle_strip_and_fan_and_lines(tmp_path):
    doc = Doc()
    quad = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], np.float32)
    pa = doc.accessor(quad)
    doc.mesh({"POSITION": pa}, mode=5)  # strip: 2 triangles, both facing +z
    doc.mesh({"POSITION": pa}, indices=doc.accessor(np.array([0, 1, 3, 2], np.uint8)), mode=6)
    doc.mesh({"POSITION": pa}, mode=1)  # lines: no surface
    for m in range(3):
        doc.node(mesh=m)
    imp = importers.import_asset(doc.save(tmp_path / "s.gltf"))
    assert len(imp.meshes) == 2
    for p, n, f in imp.meshes.values():
        assert len(f) == 2
        tri = p[f]
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        assert (cross[:, 2] > 0).all()
    assert "lines primitives" in imp.unsupported


# --- transforms ------------------------------------------------------------------------------------


def _quat(axis, degrees):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    s = math.sin(math.radians(degrees) / 2)
    return [*(axis * s), math.cos(math.radians(degrees) / 2)]


def test_nested_transforms_with_a_mirrored_node(tmp_path):
    doc = Doc()
    p, n, f = cube_arrays()
    doc.mesh(
        {"POSITION": doc.accessor(p), "NORMAL": doc.accessor(n)},
        indices=doc.accessor(f.reshape(-1).astype(np.uint32)),
    )
    child_matrix = np.eye(4)
    child_matrix[:3, :3] = np.diag([-1.0, 1.0, 1.0])  # a mirror
    child_matrix[:3, 3] = [0.0, 0.5, 0.0]
    child = doc.node(root=False, mesh=0, matrix=child_matrix.T.reshape(-1).tolist())  # column-major
    doc.node(
        children=[child], translation=[1.0, 2.0, 3.0], rotation=_quat([0, 1, 0], 90), scale=[2.0, 1.0, 1.0]
    )
    got_p, got_n, got_f = _single(importers.import_asset(doc.save(tmp_path / "m.gltf")))
    # T R S of the parent, then the child's matrix: x -> parent(child(x))
    rot = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], float)  # 90 degrees about y
    parent = np.eye(4)
    parent[:3, :3] = rot @ np.diag([2.0, 1.0, 1.0])
    parent[:3, 3] = [1, 2, 3]
    world = parent @ child_matrix
    want = p @ world[:3, :3].T + world[:3, 3]
    np.testing.assert_allclose(got_p, want, atol=1e-6)
    # mirrored: the winding is reversed so that faces still face their (transformed) normals
    tri = got_p[got_f]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert (np.einsum("ij,ij->i", cross, got_n[got_f[:, 0]]) > 0).all()
    centre = got_p.mean(axis=0)
    assert (np.einsum("ij,ij->i", got_p - centre, got_n) > 0).all()  # normals point outwards


# --- materials, lights, camera --------------------------------------------------------------------


def _lit_doc():
    doc = _triangle_doc()
    doc.json["materials"] = [
        {
            "name": "gold",
            "pbrMetallicRoughness": {
                "baseColorFactor": [1.0, 0.8, 0.3, 1.0],
                "metallicFactor": 1.0,
                "roughnessFactor": 0.25,
            },
            "extensions": {"KHR_materials_ior": {"ior": 1.7}},
        }
    ]
    doc.json["meshes"][0]["primitives"][0]["material"] = 0
    doc.json["extensions"] = {
        "KHR_lights_punctual": {
            "lights": [
                {"type": "directional", "color": [1.0, 0.5, 0.25], "intensity": 2.0},
                {"type": "point", "intensity": 10.0},
                {"type": "spot", "intensity": 5.0, "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.5}},
            ]
        }
    }
    doc.json["extensionsUsed"] = ["KHR_lights_punctual", "KHR_materials_ior"]
    down = _quat([1, 0, 0], -90)  # -Z turned to -Y
    doc.node(rotation=down, extensions={"KHR_lights_punctual": {"light": 0}})
    doc.node(translation=[0.0, 3.0, 0.0], extensions={"KHR_lights_punctual": {"light": 1}})
    doc.node(translation=[0.0, 4.0, 1.0], rotation=down, extensions={"KHR_lights_punctual": {"light": 2}})
    doc.json["cameras"] = [
        {"type": "perspective", "perspective": {"yfov": 0.6, "aspectRatio": 2.0, "znear": 0.1}}
    ]
    doc.node(translation=[0.3, 0.3, 5.0], camera=0)
    return doc


def test_materials_lights_and_camera(tmp_path):
    imp = importers.import_asset(_lit_doc().save(tmp_path / "lit.gltf"))
    assert imp.data["materials"] == {
        "gold": {
            "model": "gltf",
            "base_color": [1.0, 0.8, 0.3],
            "metallic": 1.0,
            "roughness": 0.25,
            "ior": 1.7,
        }
    }
    sun, point, spot = imp.data["lights"]
    np.testing.assert_allclose(sun["direction"], [0, -1, 0], atol=1e-12)
    assert sun["color"] == [2.0, 1.0, 0.5]  # colour x lux, SCENE_PER_LUX = 1
    assert point == {"type": "point", "position": [0.0, 3.0, 0.0], "color": [10.0, 10.0, 10.0]}
    np.testing.assert_allclose(spot["target"], [0, 3, 1], atol=1e-12)  # along the node's -Z
    assert spot["cutoff"] == pytest.approx(math.degrees(0.5))
    assert spot["beam"] == pytest.approx(math.degrees(0.2))
    cam = imp.data["camera"]
    assert cam["fov"] == pytest.approx(math.degrees(0.6))
    assert cam["resolution"] == [2 * importers.DEFAULT_HEIGHT, importers.DEFAULT_HEIGHT]
    np.testing.assert_allclose(cam["target"], [0.3, 0.3, 4.0])
    assert any("spot cone" in note for note in imp.notes)
    assert imp.unsupported == []  # every extension it uses is read
    importers.write_meshes(imp, tmp_path)
    scene = scenes.from_dict(imp.data, base_dir=tmp_path)  # a valid scene
    assert scene.materials["gold"].f0_dielectric == pytest.approx((0.7 / 2.7) ** 2)


def test_defaults_without_camera_or_lights(tmp_path):
    imp = importers.import_asset(_triangle_doc().save(tmp_path / "t.gltf"))
    centre, radius = importers.bounding_sphere(imp.meshes)
    cam = imp.data["camera"]
    eye = np.array(cam["eye"])
    # the bounding sphere fits the vertical field of view
    assert math.degrees(math.asin(radius / np.linalg.norm(eye - centre))) < cam["fov"] / 2
    np.testing.assert_allclose(
        (eye - centre) / np.linalg.norm(eye - centre),
        np.array(importers.DEFAULT_VIEW) / np.linalg.norm(importers.DEFAULT_VIEW),
    )
    (light,) = imp.data["lights"]
    assert light["type"] == "directional" and light["direction"][1] < 0
    assert imp.data["materials"]["default"] == {
        "model": "gltf",
        "base_color": [1.0, 1.0, 1.0],
        "metallic": 1.0,
        "roughness": 1.0,
    }


def test_unsupported_listed_on_one_line_and_strict_refuses(tmp_path, capsys):
    doc = _triangle_doc()
    doc.json["materials"] = [
        {
            "normalTexture": {"index": 0},
            "emissiveFactor": [1, 0, 0],
            "extensions": {"KHR_materials_clearcoat": {}},
        }
    ]
    doc.json["meshes"][0]["primitives"][0]["material"] = 0
    doc.json["animations"] = [{"channels": [], "samplers": []}]
    doc.json["extensionsUsed"] = ["KHR_materials_clearcoat", "EXT_mesh_gpu_instancing"]
    doc.json["nodes"][0]["extensions"] = {"EXT_mesh_gpu_instancing": {"attributes": {}}}
    path = doc.save(tmp_path / "u.gltf")
    imp = importers.import_asset(path)
    for what in (
        "normal maps",
        "emission",
        "KHR_materials_clearcoat",
        "animation",
        "EXT_mesh_gpu_instancing",
    ):
        assert what in imp.unsupported
    assert main(["check", str(path)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "normal maps" in err[0]
    assert main(["--strict", "check", str(path)]) == 2
    assert main(["import", str(path), "--out", str(tmp_path / "u.toml"), "--strict"]) == 2
    assert not (tmp_path / "u.toml").exists()
    assert not importers.strict()  # --strict held for that command only


# --- bad input ----------------------------------------------------------------------------------------


def _malformed(tmp_path):
    cases = {}
    cases["not_json"] = ("{not json", "not a valid glTF")
    d = _triangle_doc().save(tmp_path / "ok.gltf").read_text()
    doc = json.loads(d)
    remote = json.loads(d)
    remote["buffers"][0]["uri"] = "https://example.com/x.bin"
    cases["remote"] = (json.dumps(remote), "never fetched")
    outside = json.loads(d)
    outside["buffers"][0]["uri"] = "../../etc/passwd"
    cases["outside"] = (json.dumps(outside), "outside the asset's folder")
    huge = json.loads(d)
    huge["buffers"][0]["byteLength"] = 3 * 2**30
    cases["huge_buffer"] = (json.dumps(huge), "above the limit")
    bomb = json.loads(d)
    bomb["buffers"][0]["uri"] = "data:application/octet-stream;base64," + "A" * 40000
    cases["data_uri_bomb"] = (json.dumps(bomb), "more than byteLength")
    nodes = json.loads(d)
    nodes["nodes"] = [{}] * (importers.MAX_NODES + 1)
    cases["many_nodes"] = (json.dumps(nodes), "above the limit of 100000")
    oob = json.loads(d)
    oob["accessors"][0]["count"] = 1000
    cases["out_of_bounds"] = (json.dumps(oob), "beyond its buffer view")
    cycle = json.loads(d)
    cycle["nodes"][0]["children"] = [0]
    cases["cycle"] = (json.dumps(cycle), "reached twice")
    bad_index = json.loads(d)
    bad_index["meshes"][0]["primitives"][0]["indices"] = 99
    cases["bad_accessor"] = (json.dumps(bad_index), "does not exist")
    stride = json.loads(d)
    stride["bufferViews"][0]["byteStride"] = 4
    cases["short_stride"] = (json.dumps(stride), "less than an element")
    draco = json.loads(d)
    draco["extensionsRequired"] = ["KHR_draco_mesh_compression"]
    cases["draco"] = (json.dumps(draco), "not supported")
    assert doc
    return cases


def test_malformed_assets_are_bad_input(tmp_path, capsys):
    for name, (text, expect) in _malformed(tmp_path).items():
        path = tmp_path / f"{name}.gltf"
        path.write_text(text)
        assert main(["check", str(path)]) == 2, name
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and expect in err[0] and f"{name}.gltf" in err[0], (name, err)
        assert "Traceback" not in err[0]
    (tmp_path / "empty.glb").write_bytes(b"glTF\x02\x00\x00\x00\x0c\x00\x00\x00")
    assert main(["check", str(tmp_path / "empty.glb")]) == 2


# --- OBJ + MTL ------------------------------------------------------------------------------------------

MTL = """\
newmtl shiny
illum 2
Ka 0.1 0.1 0.1
Kd 0.6 0.2 0.2
Ks 0.3 0.3 0.3
Ns 50

newmtl matte
illum 1
Kd 0.2 0.6 0.2
Ks 0.5 0.5 0.5
Ns 10

newmtl flat
illum 0
Kd 0.2 0.2 0.6

newmtl zero
illum 2
Kd 0.5 0.5 0.5
Ks 0.2 0.2 0.2
Ns 0
d 0.5
map_Kd wood.png
"""


def _obj(tmp_path):
    lines = ["mtllib m.mtl"]
    for k, name in enumerate(["shiny", "matte", "flat", "zero"]):
        x = 2.0 * k
        lines += [f"v {x} 0 0", f"v {x + 1} 0 0", f"v {x} 1 0", f"v {x + 1} 1 0"]
    for k, name in enumerate(["shiny", "matte", "flat", "zero"]):
        b = 4 * k + 1
        lines += [f"usemtl {name}", f"f {b} {b + 1} {b + 2}", f"f {b + 1} {b + 3} {b + 2}"]
    (tmp_path / "m.mtl").write_text(MTL)
    from PIL import Image

    Image.new("RGB", (2, 2), (200, 100, 50)).save(tmp_path / "wood.png")
    path = tmp_path / "four.obj"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_obj_mtl_groups(tmp_path):
    imp = importers.import_asset(_obj(tmp_path))
    m = imp.data["materials"]
    assert m["shiny"] == {
        "model": "phong",
        "kd": [0.6, 0.2, 0.2],
        "ks": [0.3, 0.3, 0.3],
        "shininess": 50.0,
        "ka": [0.1, 0.1, 0.1],
    }
    assert m["matte"]["ks"] == [0.0, 0.0, 0.0] and m["matte"]["kd"] == [0.2, 0.6, 0.2]  # illum 1
    assert m["flat"]["ks"] == [0.0, 0.0, 0.0]
    assert m["zero"]["shininess"] == 0.0
    assert len(imp.meshes) == 4 and {o["material"] for o in imp.data["objects"]} == set(m)
    for what in ("d (dissolve)", "map_Kd on faces without vt (rendered untextured)"):
        assert what in imp.unsupported
    for p, n, f in imp.meshes.values():
        assert len(f) == 2 and np.allclose(np.abs(n[:, 2]), 1.0)


def test_obj_tabs_relative_indices_and_mtl_comments(tmp_path):
    """Legal OBJ that trimesh 5.2 misreads on its own: a tab after ``v``, relative face indices
    (counted back from the vertices read so far), an MTL value line with a trailing comment."""
    (tmp_path / "c.mtl").write_text("newmtl a\nKa 0.2 0.3 0.4 # comment\nKd 0.5 0.5 0.5\nKe 0 0 0\n")
    text = "mtllib c.mtl\nusemtl a\n"
    for k in range(2):  # two quads, each written with its own four vertices then f -4 -3 -2 -1
        text += "".join(f"v\t{x + 3 * k} {y} 0\n" for x, y in ((0, 0), (1, 0), (1, 1), (0, 1)))
        text += "f -4 -3 -2 -1\n"
    (tmp_path / "tabs.obj").write_text(text)
    imp = importers.import_asset(tmp_path / "tabs.obj")
    ((p, n, f),) = imp.meshes.values()
    assert len(p) == 8 and len(f) == 4  # both quads, not the last one twice
    assert sorted(set(p[:, 0])) == [0.0, 1.0, 3.0, 4.0]
    assert imp.data["materials"]["a"]["ka"] == [0.2, 0.3, 0.4]  # the commented line kept
    assert not any("Ke" in u for u in imp.unsupported)  # Ke 0 0 0 emits nothing: not listed


def _textured_quad(tmp_path, map_kd="tex/top.png", vt=True):
    """A unit quad in z = 0 facing +z, vt = (x, y), its MTL's map_Kd an image bright in its top
    half (sRGB 230) and dark in its bottom half (sRGB 20)."""
    from PIL import Image

    (tmp_path / "tex").mkdir(exist_ok=True)
    rows = np.where(np.arange(16)[:, None, None] < 8, np.uint8(230), np.uint8(20))
    Image.fromarray((rows * np.ones((16, 16, 3), np.uint8)).astype(np.uint8)).save(
        tmp_path / "tex" / "top.png"
    )
    (tmp_path / "q.mtl").write_text(
        f"newmtl painted\nillum 2\nKd 0.9 0.9 0.9\nKs 0.05 0.05 0.05\nNs 20\nmap_Kd {map_kd}\n"
    )
    corners = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
    if vt:
        corners += "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
        faces = "f 1/1 2/2 3/3\nf 1/1 3/3 4/4\n"
    else:
        faces = "f 1 2 3\nf 1 3 4\n"
    path = tmp_path / "quad.obj"
    path.write_text(f"mtllib q.mtl\n{corners}usemtl painted\n{faces}")
    return path


def test_obj_map_kd_is_rendered_and_agrees_with_the_reference(tmp_path, capsys):
    """map_Kd becomes the Phong material's base_color_texture (multiplying Kd), with the OBJ's
    vt flipped to the scene's convention (v down the image): the image's top row lies at the
    quad's top edge (vt v = 1), and local and reference agree to float rounding."""
    path = _textured_quad(tmp_path)
    imp = importers.import_asset(path)
    (material,) = imp.data["materials"].values()
    assert material["base_color_texture"] == "painted_base_color.png" and not imp.unsupported
    assert (
        main(
            [
                "compare",
                str(path),
                "--preset",
                "physical",
                "--resolution",
                "40x40",
                "--json",
                "--out",
                str(tmp_path / "o"),
            ]
        )
        == 0
    )
    covered = json.loads(capsys.readouterr().out)["metrics"]  # the headline: the covered figures
    assert covered["ssim"] > 0.9999 and covered["psnr"] > 100
    from lightcheck.store import storage

    local = storage.read_image(tmp_path / "o" / "local.exr").mean(axis=-1)
    rows = np.nonzero(local.max(axis=1) > 0)[0]
    top, bottom = rows[: len(rows) // 3], rows[-len(rows) // 3 :]
    lit = lambda r: local[r][local[r] > 0].mean()  # noqa: E731
    assert lit(top) > 5 * lit(bottom)  # the bright half of the image at the quad's top


def test_obj_map_kd_bad_input_is_one_line(tmp_path, capsys):
    cases = {
        "missing": ("tex/nothing.png", "map_Kd tex/nothing.png: no such file"),
        "outside": ("../x.png", "lies outside the asset's folder"),
        "not an image": ("notes.txt", "notes.txt: not an image"),
    }
    for name, (map_kd, expect) in cases.items():
        folder = tmp_path / name.replace(" ", "_")
        folder.mkdir()
        (tmp_path / "x.png").write_bytes(b"")
        (folder / "notes.txt").write_text("not pixels")
        path = _textured_quad(folder, map_kd)
        assert main(["check", str(path)]) == 2, name
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and expect in err[0] and "Traceback" not in err[0], (name, err)
    folder = tmp_path / "options"
    folder.mkdir()
    imp = importers.import_asset(_textured_quad(folder, "-s 2 2 1 tex/top.png"))
    assert "base_color_texture" not in next(iter(imp.data["materials"].values()))
    assert any(u.startswith("map_Kd options") for u in imp.unsupported)
    folder = tmp_path / "no_vt"
    folder.mkdir()
    imp = importers.import_asset(_textured_quad(folder, vt=False))
    assert "map_Kd on faces without vt (rendered untextured)" in imp.unsupported


def test_obj_renders_with_ns_zero_stable(tmp_path):
    path = _obj(tmp_path)
    out = tmp_path / "o.exr"
    assert main(["render", str(path), "--out", str(out), "--resolution", "48x32", "--spp", "1"]) == 0
    from lightcheck.store import storage

    img = storage.read_image(out)
    assert np.isfinite(img).all() and img.max() > 0


# --- the CLI and scenes -----------------------------------------------------------------------------------


def test_import_writes_an_editable_scene(tmp_path, capsys):
    asset = _lit_doc().save(tmp_path / "lit.glb", "glb")
    out = tmp_path / "scenes" / "lit.toml"
    out.parent.mkdir()
    assert main(["import", str(asset), "--out", str(out)]) == 0
    scene = scenes.load(out)
    direct = scenes.load(asset)
    assert scene.materials == direct.materials and scene.lights == direct.lights
    assert scene.camera == direct.camera
    assert (out.parent / "lit_meshes").is_dir()
    assert main(["import", str(asset), "--out", str(tmp_path / "x.txt")]) == 2


def test_toml_mesh_object_uses_the_assets_materials(tmp_path):
    _lit_doc().save(tmp_path / "lit.gltf")
    scene_text = """format = 2
title = "wrapped"
[camera]
eye = [0.0, 0.5, 4.0]
target = [0.0, 0.3, 0.0]
fov = 40.0
resolution = [32, 24]
[materials.red]
kd = [0.8, 0.1, 0.1]
[[objects]]
shape = "mesh"
file = "lit.gltf"
translate = [1.0, 0.0, 0.0]
[[objects]]
shape = "mesh"
file = "lit.gltf"
material = "red"
[[lights]]
type = "point"
position = [0.0, 3.0, 3.0]
"""
    (tmp_path / "w.toml").write_text(scene_text)
    scene = scenes.load(tmp_path / "w.toml")
    assert [o.material for o in scene.objects] == ["lit-gold", "red"]
    assert scene.objects[0].translate == (1.0, 0.0, 0.0)
    assert scene.materials["lit-gold"].model == "gltf"


def test_null_imported_gltf_under_delta_lights(tmp_path):
    """An imported gltf asset, physical preset, no shadows: equals the reference to float rounding."""
    from lightcheck import localmodel, reference
    from lightcheck.figures import metrics
    from lightcheck.runs import session
    from lightcheck.scenes import meshes

    doc = Doc()
    sphere = meshes.sphere(96)
    pa, na = doc.interleaved(sphere.positions, sphere.normals)
    ia = doc.accessor(sphere.faces.reshape(-1).astype(np.uint32))
    doc.json["materials"] = [
        {
            "name": "copper",
            "pbrMetallicRoughness": {
                "baseColorFactor": [0.95, 0.64, 0.54, 1],
                "metallicFactor": 1.0,
                "roughnessFactor": 0.4,
            },
        },
        {
            "name": "plastic",
            "pbrMetallicRoughness": {
                "baseColorFactor": [0.15, 0.3, 0.7, 1],
                "metallicFactor": 0.0,
                "roughnessFactor": 0.6,
            },
            "extensions": {"KHR_materials_ior": {"ior": 1.8}},
        },
    ]
    for m in range(2):
        doc.mesh({"POSITION": pa, "NORMAL": na}, indices=ia, material=m)
    doc.node(mesh=0, translation=[-0.9, 0.0, 0.0], scale=[0.7, 0.7, 0.7])
    doc.node(mesh=1, translation=[0.9, 0.0, 0.0], scale=[-0.7, 0.7, 0.7])  # mirrored
    doc.json["extensions"] = {
        "KHR_lights_punctual": {
            "lights": [
                {"type": "point", "intensity": 12.0, "color": [1.0, 0.9, 0.8]},
                {"type": "directional", "intensity": 1.5},
            ]
        }
    }
    doc.node(translation=[0.5, 2.0, 3.0], extensions={"KHR_lights_punctual": {"light": 0}})
    doc.node(rotation=_quat([1, 0, 0], -60), extensions={"KHR_lights_punctual": {"light": 1}})
    path = doc.save(tmp_path / "null.glb", "glb")
    scene = scenes.with_overrides(
        scenes.load(path),
        {
            "local.preset": "physical",
            "effects.shadows": False,
            "camera.resolution": [96, 72],
            "camera.spp": 4,
        },
    )
    session.ensure()
    local = localmodel.render(scene)
    ref = reference.Renderer(scene).render()
    assert (ref.max(axis=-1) > 0.05).mean() > 0.1, "the scene must show lit surfaces"
    agree = metrics.agreement(local, ref, rtol=1e-4, atol=1e-6)
    assert agree["share_within"] >= 0.999, agree
    classic = localmodel.render(scenes.with_overrides(scene, {"local.preset": "classic"}))
    assert metrics.agreement(classic, ref, rtol=1e-4, atol=1e-6)["share_within"] < 0.9


def test_compare_takes_an_asset_and_folders_list_assets(tmp_path, capsys):
    path = _triangle_doc().save(tmp_path / "duck.glb", "glb")
    assert main(["compare", str(path), "--resolution", "24x16", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["scene_file"].endswith("duck.glb") and out["scene"] == "duck"
    _obj(tmp_path)
    (tmp_path / "bare.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "notes.txt").write_text("x")
    assert [Path(p).name for p in scenes.scene_files([tmp_path])] == ["duck.glb", "four.obj"]


def test_trimesh_exports_agree_with_trimesh(tmp_path):
    """An asset trimesh writes (a scene graph with transforms, PBR materials) comes in where trimesh
    itself puts it: the same world-space vertices as trimesh's own dump."""
    import trimesh

    a = trimesh.creation.icosphere(subdivisions=1)
    a.visual = trimesh.visual.TextureVisuals(
        material=trimesh.visual.material.PBRMaterial(
            name="red", baseColorFactor=[200, 20, 20, 255], metallicFactor=0.2, roughnessFactor=0.7
        )
    )
    b = trimesh.creation.box()
    scene = trimesh.Scene()
    scene.add_geometry(
        a,
        node_name="ball",
        transform=trimesh.transformations.rotation_matrix(0.7, [0, 1, 1], point=[1, 0, 0]),
    )
    mirror = np.diag([1.0, -2.0, 1.0, 1.0])
    mirror[:3, 3] = [3, 0, 0]
    scene.add_geometry(b, node_name="box", transform=mirror)
    path = tmp_path / "tm.glb"
    scene.export(str(path))
    imp = importers.import_asset(path)
    ours = np.concatenate([p for p, _, _ in imp.meshes.values()])
    theirs = np.concatenate([g.vertices for g in scene.dump()])

    def unique(v):  # no NORMAL written: ours are flat (split)
        return np.unique(np.round(v, 5), axis=0)

    np.testing.assert_allclose(unique(ours), unique(theirs), atol=2e-5)
    red = [m for m in imp.data["materials"].values() if m.get("metallic") == pytest.approx(0.2)]
    assert red and red[0]["roughness"] == pytest.approx(0.7)
    assert red[0]["base_color"] == pytest.approx([200 / 255, 20 / 255, 20 / 255], abs=1e-3)
    # and an OBJ + MTL trimesh writes: Kd through
    obj = tmp_path / "tm.obj"
    b2 = trimesh.creation.box()
    b2.visual = trimesh.visual.TextureVisuals(
        material=trimesh.visual.material.SimpleMaterial(
            name="blue", diffuse=[20, 40, 200, 255], specular=[50, 50, 50, 255], glossiness=30.0
        )
    )
    obj.write_text(trimesh.exchange.obj.export_obj(b2, mtl_name="tm.mtl", return_texture=True)[0])
    _, files = trimesh.exchange.obj.export_obj(b2, mtl_name="tm.mtl", return_texture=True)
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    imp = importers.import_asset(obj)
    (mat,) = imp.data["materials"].values()
    assert mat["kd"] == pytest.approx([20 / 255, 40 / 255, 200 / 255], abs=1e-3)
    assert len(next(iter(imp.meshes.values()))[2]) == 12


def test_mutated_gltf_is_read_or_refused_in_one_line(tmp_path, capsys):
    """Each value of a small asset replaced by an odd one (None, -1, 1e40, a string, a list, ...):
    read (exit 0) or bad input (exit 2), one stderr line, never a traceback."""
    import random

    doc = _lit_doc()
    base = json.loads(doc.save(tmp_path / "base.gltf").read_text())
    odd = [None, -1, 0, 1e40, "x", [], {}, [1, 2], True, 2**40]

    def paths(o, pre=()):
        items = o.items() if isinstance(o, dict) else enumerate(o) if isinstance(o, list) else ()
        for k, v in items:
            if k != "uri":
                yield pre + (k,)
                yield from paths(v, pre + (k,))

    where = list(paths(base))
    rng = random.Random(7)
    for trial in range(80):
        data = json.loads(json.dumps(base))
        path, value = rng.choice(where), rng.choice(odd)
        node = data
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
        asset = tmp_path / f"m{trial}.gltf"
        asset.write_text(json.dumps(data))
        rc = main(["check", str(asset)])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc in (0, 2) and len(err) == 1 and "Traceback" not in err[0], (path, value, rc, err)


@pytest.mark.parametrize("dtype", [np.int8, np.uint8, np.int16, np.uint16, np.uint32, np.float32])
@pytest.mark.parametrize("width", [1, 2, 3, 4])
def test_every_component_type_and_width_is_decoded(tmp_path, dtype, width):
    """The accessor reader on each component type x SCALAR..VEC4, plain and normalized, in a
    strided view with padding: the values the spec defines (normalized: c / max, at least -1)."""
    import pygltflib

    rng = np.random.default_rng(3)
    if np.dtype(dtype).kind == "f":
        values = rng.normal(size=(5, width)).astype(dtype)
    else:
        info = np.iinfo(dtype)
        values = rng.integers(info.min, info.max, size=(5, width), endpoint=True).astype(dtype)
        values[0, 0] = info.min
    doc = Doc()
    element = values.itemsize * width
    stride = (element + 3) // 4 * 4 + 4
    rows = np.zeros((5, stride), np.uint8)
    rows[:, :element] = values.view(np.uint8).reshape(5, element)
    view = doc.view(rows.tobytes(), stride=stride)
    plain = doc.accessor(values, view=view)
    normed = doc.accessor(values, view=view, normalized=np.dtype(dtype).kind != "f")
    path = doc.save(tmp_path / "a.gltf")
    gltf = pygltflib.GLTF2().load_json(str(path))
    reader = importers._Accessors(path, gltf, importers._gltf_buffers(path, gltf, None))
    np.testing.assert_array_equal(reader.read(plain, "x"), values.astype(np.float64))
    if np.dtype(dtype).kind != "f":
        want = np.maximum(values.astype(np.float64) / np.iinfo(dtype).max, -1.0)
        np.testing.assert_allclose(reader.read(normed, "x"), want)


def test_malformed_obj_is_bad_input(tmp_path, capsys):
    tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
    cases = {
        "binary": (b"\xf1\x00\xff" * 100, "not UTF-8"),
        "index": (b"v 0 0 0\nv 1 0 0\nf 1 2 99\n", "cannot read the OBJ"),
        "outside": (f"mtllib ../x.mtl\n{tri}f 1 2 3\n".encode(), "outside the asset's folder"),
        "nan": (b"v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", "not finite"),
        "empty": (b"# nothing\n", "no triangle geometry"),
    }
    for name, (data, expect) in cases.items():
        path = tmp_path / f"{name}.obj"
        path.write_bytes(data)
        assert main(["check", str(path)]) == 2, name
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and expect in err[0] and f"{name}.obj" in err[0], (name, err)
