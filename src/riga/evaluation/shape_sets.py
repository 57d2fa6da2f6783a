"""Named sets of object meshes for the ``shapes`` benchmark, and their seeded ModelNet pairs.

* ``held-out``: 32 meshes of CGAL 5.5.1's ``data/meshes`` that no training run read, chosen by
  the rule of ``experiments/object-generalisation/README.md`` before the object model was
  trained on more shapes (fetch them with ``scripts/fetch-held-out-meshes.sh``; the folder is
  ``$RIGA_HELD_OUT_MESHES``, else ``data/held-out-meshes/cgal`` of the checkout);
* ``shared``: the 16 shared meshes under ``$RIGA_DATA/objects`` (training shapes of the shipped
  object weights since they were trained on more shapes).

Pairs: seed s samples each surface with seed s (2,048 points, the first 1,024 used) and draws
pair k of mesh m from ``pair_rng(100000 s + 1000 k + m)``, so seeds share no pair.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence

from riga.errors import InputError

HELD_OUT_MESHES = (
    "ALSTOM_TEST4.off", "ChineseDragon-10kv.off", "anchor.off", "armadillo.off", "b9_mesh.off", "bear.off",
    "blobby.off", "boeing.off", "bones.off", "bull.off", "cactus.off", "camel.off", "cheese.off",
    "couplingdown.off", "dino.off", "diplodocus.off", "elephant.off", "elk.off", "femur.off", "hand.off",
    "head.off", "helmet.off", "homer.off", "lion-head.off", "lion.off", "man.off", "mannequin-devil.off",
    "mech-holes-shark.off", "oblong.off", "pig.off", "retinal.off", "triceratops.off",
)
SHARED_MESHES = (
    "modelnet40-meshes/airplane_0627.off", "modelnet40-meshes/bed_0516.off",
    "modelnet40-meshes/modelnet_airplane_0675.off",
    "scanned-and-cad-models/beetle.obj", "scanned-and-cad-models/cow.obj", "scanned-and-cad-models/fandisk.obj",
    "scanned-and-cad-models/igea.ply", "scanned-and-cad-models/nefertiti.obj", "scanned-and-cad-models/rocker-arm.obj",
    "scanned-and-cad-models/spot.obj", "scanned-and-cad-models/stanford-bunny.obj", "scanned-and-cad-models/teapot.obj",
    "trimesh-models/chair_model.obj", "trimesh-models/featuretype.STL",
    "trimesh-models/rabbit.obj", "trimesh-models/teapot.stl",
)
SHAPE_SETS = ("held-out", "shared")


def held_out_root() -> Path:
    """The folder of the held-out meshes: ``$RIGA_HELD_OUT_MESHES``, else
    ``data/held-out-meshes/cgal`` under the current directory, else under the source checkout."""
    env = os.environ.get("RIGA_HELD_OUT_MESHES")
    if env:
        return Path(env).expanduser().resolve()
    here = Path.cwd() / "data" / "held-out-meshes" / "cgal"
    if here.is_dir():
        return here.resolve()
    return (Path(__file__).resolve().parents[3] / "data" / "held-out-meshes" / "cgal").resolve()


def shape_set_paths(name: str, root: str | Path | None = None) -> list[Path]:
    """The mesh files of shape set ``name``; ``root``: its folder (default: the set's own).
    Raises InputError naming the missing file and how to get the set."""
    if name == "held-out":
        base = Path(root) if root else held_out_root()
        files, how = HELD_OUT_MESHES, "run scripts/fetch-held-out-meshes.sh or set RIGA_HELD_OUT_MESHES"
    elif name == "shared":
        from riga.paths import data_root

        base = Path(root) if root else data_root() / "objects"
        files, how = SHARED_MESHES, "set RIGA_DATA to the shared data folder"
    else:
        raise InputError(f"unknown shape set {name!r}; choose from {', '.join(SHAPE_SETS)}")
    paths = [base / f for f in files]
    missing = [p for p in paths if not p.is_file()]
    if missing:
        raise InputError(f"shape set {name!r}: {len(missing)} of {len(paths)} meshes missing "
                         f"(first: {missing[0]}); {how}")
    return paths


def shape_pairs(paths: Sequence[Path], seed: int, pairs_per_mesh: int = 2, max_angle_deg: float = 180.0,
                noise: bool = True, limit: int | None = None):
    """The seeded ModelNet-protocol pairs of the meshes (module docstring); ``limit``: the first
    ``limit`` meshes only. Each pair's ``meta`` names its mesh, seed and k."""
    from riga.data.modelnet import ModelNetMeshPairs, ModelNetProtocol, make_modelnet_pair, pair_rng

    proto = ModelNetProtocol(max_angle_deg=max_angle_deg, noise=noise)
    paths = list(paths)[:limit] if limit else list(paths)
    ds = ModelNetMeshPairs(paths, proto, points_per_mesh=2048, seed=seed)
    out = []
    for m in range(len(ds)):
        for k in range(pairs_per_mesh):
            rng = pair_rng(proto, 100000 * int(seed) + 1000 * k + m, train=False)
            out.append(make_modelnet_pair(ds.points(m), rng, proto, name=f"s{seed}-{ds.paths[m].stem}-{k}",
                                          meta=dict(mesh=ds.paths[m].stem, seed=int(seed), k=k, scene="objects")))
    return out
