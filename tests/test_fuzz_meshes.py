"""Issue 25: the fuzzer mutates mesh files and shaders too (fuzz_helpers.mesh_mutant, shader_mutant).

Mesh mutants (PLY ascii and binary, OBJ: counts, indices, negative and huge ones,
NaN, truncation, flipped bytes, index types, polygons) go through the checks and,
where accepted, through Mitsuba's loader, in a child process: a SIGSEGV there
(9 of them before) fails the test with its seed instead of killing the suite.
Shader mutants go through lightcheck's reading of a shader (size, arrays,
encodings, includes): a ShaderError of one line naming the file, or text.
Two seeds, as in test_fuzz_scenes.py.
"""

from __future__ import annotations

import json
import random
import subprocess
import sys

import pytest

import fuzz_helpers
from test_fuzz_scenes import FIXED_SEED, RANDOM_SEED

pytestmark = pytest.mark.usefixtures("address_space")  # issue 25: under 4 GB of address space

MESHES = 120

CHILD = r"""
import json, random, sys
from pathlib import Path
sys.path.insert(0, sys.argv[3])
import fuzz_helpers
import mitsuba as mi
mi.set_variant("llvm_ad_rgb")
from lightcheck.scenes import meshcheck, meshes
rng, folder = random.Random(int(sys.argv[1])), Path(sys.argv[2])
out = []
for i in range(int(sys.argv[4])):
    name, blob, what = fuzz_helpers.mesh_mutant(rng)
    path = folder / f"{i}-{name}"
    path.write_bytes(blob)
    print(what, path, file=sys.stderr, flush=True)  # the last line names a crash's mutant
    try:
        mesh = meshes.load_file(path)
        assert mesh.faces.max() < len(mesh.positions), what
        out.append([what, "loaded", ""])
    except ValueError as exc:
        out.append([what, "refused", str(exc)])
print(json.dumps(out))
"""


@pytest.mark.parametrize("seed", [FIXED_SEED, RANDOM_SEED], ids=["fixed-seed", "random-seed"])
def test_mesh_mutants_never_crash_the_loader(seed, tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            CHILD,
            str(seed),
            str(tmp_path),
            str(fuzz_helpers.__file__.rsplit("/", 1)[0]),
            str(MESHES),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    last = proc.stderr.strip().splitlines()[-1:] or ["?"]
    assert proc.returncode == 0, f"seed {seed}: rc {proc.returncode} at {last[0]}"
    results = json.loads(proc.stdout)
    assert len(results) == MESHES
    for what, outcome, reason in results:
        if outcome == "refused":
            assert "\n" not in reason and len(reason) < 300 and reason.startswith("cannot read mesh"), (
                what,
                reason,
            )
        must = ("/index", "/huge", "/two", "/empty-face") + (
            () if what.startswith("obj") else ("/negative", "/float-type")
        )  # -k is OBJ's relative index
        if what.endswith(must):
            assert outcome == "refused", (seed, what)
    loaded = sum(1 for r in results if r[1] == "loaded")
    print(f"\n[fuzz meshes] seed {seed}: {MESHES} mutants, {loaded} loaded, {MESHES - loaded} refused")


@pytest.mark.parametrize("seed", [FIXED_SEED, RANDOM_SEED], ids=["fixed-seed", "random-seed"])
def test_shader_mutants_are_text_or_one_line(seed, tmp_path):
    from lightcheck.glsl import interface, program

    rng = random.Random(seed)
    for i in range(40):
        blob, fault = fuzz_helpers.shader_mutant(rng)
        path = tmp_path / "sub" / f"{i}.frag"
        path.parent.mkdir(exist_ok=True)
        path.write_bytes(blob)
        try:
            program.assemble(path)
            interface.check_output(path)
            outcome = "ok"
        except program.ShaderError as exc:
            line = str(exc)
            assert "\n" not in line and len(line) < 300 and line.startswith(str(path)), (fault, line)
            outcome = "refused"
        if fault in ("array", "latin1", "include-abs", "include-up", "huge", "two-outs"):
            assert outcome == "refused", (seed, fault)
