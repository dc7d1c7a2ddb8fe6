"""The reference scene as Mitsuba XML (``lightcheck export SCENE --mitsuba scene.xml``).

The XML is the dictionary :class:`reference.renderer.Renderer` loads (sensor, film, sampler,
the world-space meshes as PLY files beside it, their BSDFs, the emitters, the planned
integrator), so ``mi.load_file`` renders the yardstick without lightcheck's code paths.
The project's own plugins (``lc_phong``, ``lc_blinnphong``, ``lc_gltf``, ``lc_direct``) are
Python plugins: register them for the variant with one import before loading
(``import lightcheck.reference.plugins``). The one difference from lightcheck's own render:
lightcheck drops non-finite samples (``emitter_sum.finite``); a scene that produces none
renders the same.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import mitsuba as mi

from lightcheck.scenes import stage as stage_module

from . import bsdfs, emitters, microfacet
from .plan import plan as make_plan

#: The XML tag of each plugin type the reference uses.
TAGS = {
    "perspective": "sensor",
    "hdrfilm": "film",
    "box": "rfilter",
    "independent": "sampler",
    "multijitter": "sampler",
    "stratified": "sampler",
    "directional": "emitter",
    "point": "emitter",
    "spot": "emitter",
    "area": "emitter",
    "constant": "emitter",
    "sphere": "shape",
    "path": "integrator",
    "direct": "integrator",
    "lc_direct": "integrator",
    bsdfs.PHONG: "bsdf",
    bsdfs.BLINN_PHONG: "bsdf",
    "lc_gltf": "bsdf",
    "rgb": "rgb",
}
POINTS = {"position", "center", "origin", "target"}


def _number(v) -> str:
    return repr(float(v))


def _element(key: str | None, value, indent: str, out: list[str]) -> None:
    name = f" name={quoteattr(key)}" if key else ""
    if isinstance(value, dict):
        kind = value["type"]
        if kind == "rgb":
            out.append(f'{indent}<rgb{name} value="{", ".join(_number(c) for c in value["value"])}"/>')
            return
        tag = TAGS[kind]
        out.append(f"{indent}<{tag} type={quoteattr(kind)}{name}>")
        for k, v in value.items():
            if k != "type":
                _element(k, v, indent + "    ", out)
        out.append(f"{indent}</{tag}>")
    elif isinstance(value, bool):
        out.append(f'{indent}<boolean{name} value="{str(value).lower()}"/>')
    elif isinstance(value, int):
        out.append(f'{indent}<integer{name} value="{value}"/>')
    elif isinstance(value, float):
        out.append(f'{indent}<float{name} value="{_number(value)}"/>')
    elif isinstance(value, str):
        out.append(f"{indent}<string{name} value={quoteattr(value)}/>")
    elif isinstance(value, (list, tuple)):
        tag = "point" if key in POINTS else "vector"
        x, y, z = (_number(c) for c in value)
        out.append(f'{indent}<{tag}{name} x="{x}" y="{y}" z="{z}"/>')
    elif isinstance(value, mi.ScalarTransform4f):
        rows = [_number(value.matrix[r][c]) for r in range(4) for c in range(4)]
        out.append(f'{indent}<transform{name}><matrix value="{" ".join(rows)}"/></transform>')
    else:
        raise TypeError(f"{key}: cannot write {type(value).__name__} as Mitsuba XML")


def write_xml(scene, out: Path, spp: int | None = None) -> list[Path]:
    """Write ``out`` (the XML) and one ``out.stem-object_NNN.ply`` per object beside it;
    returns the files written. ``spp``: the reference's samples per pixel (default: planned)."""
    bsdfs.register()
    microfacet.register()
    plan = make_plan(scene, spp)
    out = Path(out)
    lines = ['<scene version="3.0.0">']
    _element(None, stage_module.sensor_dict(scene, plan.spp, sampler=plan.sampler), "    ", lines)
    written = []
    for i, obj in enumerate(scene.objects):
        material = scene.material_of(obj)
        bsdf = (
            microfacet.material_dict(material) if material.model == "gltf" else bsdfs.material_dict(material)
        )
        mesh = stage_module.world_mesh(scene, i)
        ply = out.with_name(f"{out.stem}-{stage_module.object_key(i)}.ply")
        mesh.write_ply(str(ply))
        written.append(ply)
        lines.append(f'    <shape type="ply" name={quoteattr(stage_module.object_key(i))}>')
        lines.append(f'        <string name="filename" value={quoteattr(ply.name)}/>')
        _element(None, bsdf, "        ", lines)
        lines.append("    </shape>")
    for value in emitters.emitters(scene).values():
        _element(None, value, "    ", lines)
    _element(None, plan.integrator_dict(scene), "    ", lines)
    lines.append("</scene>")
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return [out, *written]
