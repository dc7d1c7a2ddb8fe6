"""The scene as a rung sees it: lights matched at d_ref, Phong shading on every object."""

from __future__ import annotations

import math


def reference_distance(scene, light) -> float:
    """d_ref of a point-like light: a spot's distance to its target, else to the scene's
    centre, which is the camera's target (the point the view is aimed at)."""
    aim = light.target if light.type == "spot" else scene.camera.target
    return float(math.dist(light.position, aim))


def matched_lights(scene):
    """The scene with each point, spot and area light's colour scaled by 1/d_ref^2: an
    unattenuated light then delivers at d_ref what the attenuated one does."""
    lights = []
    for light in scene.lights:
        if light.type != "directional":
            d = max(reference_distance(scene, light), 1e-12)
            light = light.model_copy(update={"color": tuple(c / (d * d) for c in light.color)})
        lights.append(light)
    return scene.model_copy(update={"lights": lights})


def phong_everywhere(scene):
    """The scene with every object's own ``shading`` removed (the config's applies)."""
    return scene.model_copy(
        update={"objects": [o.model_copy(update={"shading": None}) for o in scene.objects]}
    )
