"""Two ladders: what each approximation costs, and what each mistake costs (docs/physics.md).

**Approximations** (choices the lecture makes on purpose), on top of ``physical``:

1. ``physical`` -- the preset that equals the reference where it simulates nothing the
   local model lacks, with Phong shading forced on *every* object (so no shading switch
   hides in what remains);
2. each approximation alone on top of it -- only those that can matter for the scene;
   the others are listed with the reason;
3. ``+ shadow rays`` where the reference has shadows;
4. ``classic`` -- all of them together, on the scene as written.

What no switch removes is split, wherever a scene has more than one of them, into light
size (the reference with each area light replaced by a point of the same intensity; on the
direct light where the scene has indirect light),
ambient occlusion (the reference's ambient-only render against the local model's
unoccluded ambient), indirect light (``path`` against ``direct``) and the reference's own
noise floor (two references with independent seeds).

**Mistakes** (bugs the lecture warns against), on top of ``classic``: each alone, then
``naive`` (all of them).

Every switch is data: its kind, the config change, a relevance predicate, the formula it
computes next to the one it replaces, and what it drops.

The package, along its seams: :mod:`.switches` (the switch data and the relevance
predicates), :mod:`.variants` (the scene as a rung sees it), :mod:`.ladders` (rungs,
ladders and :func:`scene_ladder`, the one entry point), :mod:`.leftover` (what no switch
removes) and :mod:`.tables` (the text table). Everything is importable from
``lightcheck.ablate`` as before.
"""

from __future__ import annotations

from .ladders import Ladder, Rung, ladder, mistakes_ladder, remembering, scene_ladder
from .leftover import Part, leftover_parts
from .switches import APPROXIMATIONS, MISTAKES, SWITCHES, Context, Kind, Switch
from .tables import table_lines
from .variants import matched_lights, phong_everywhere, reference_distance

__all__ = [
    "APPROXIMATIONS",
    "MISTAKES",
    "SWITCHES",
    "Context",
    "Kind",
    "Ladder",
    "Part",
    "Rung",
    "Switch",
    "ladder",
    "leftover_parts",
    "matched_lights",
    "mistakes_ladder",
    "phong_everywhere",
    "reference_distance",
    "remembering",
    "scene_ladder",
    "table_lines",
]
