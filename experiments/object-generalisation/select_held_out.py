"""Apply the hold-out rule of README.md to CGAL 5.5.1's data/meshes (scripts/fetch-held-out-meshes.sh)
and print the chosen files with the reason each other file is left out.

    .venv/bin/python experiments/object-generalisation/select_held_out.py data/held-out-meshes/cgal [FILE ...]

Self-symmetry test: 4,096 surface points of the unit-sphere-normalised mesh against an
independent 4,096-point sample; point-to-point ICP (threshold 0.05, 50 iterations) from 9
rotations about each principal axis (90°, 180°, 270°, 120°, 240°, 72°, 144°, 60°, 300°) and
from 48 seeded random rotations; the shape is self-symmetric when ICP ends ≥ 10° away from the
identity with an RMS nearest-neighbour distance ≤ 1.25 × that of the two samples at the
identity (the sampling floor).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import open3d as o3d

from riga.data.modelnet import normalize_unit_sphere
from riga.geometry.io import read_mesh
from riga.geometry.sampling import sample_triangles
from riga.geometry.se3 import axis_angle_to_matrix, random_rotation

MIN_BYTES = 15_000
VARIANTS = {"anchor_dense", "bear_bis", "blobby-shuffled", "blobby_3cc", "cylinder_locally_refined",
            "elephant-with-holes", "refined_elephant", "fandisk_large", "knot1", "knot2", "oblong-shuffled",
            "pinion_small", "rotor_small", "b9.ply", "pig.stl"}  # by file name where the stem is shared
SHARED = {"cow", "fandisk", "nefertiti", "bunny00"}  # shapes among the shared meshes (training shapes)
TEST_SURFACES = {"patch-01", "patch-20", "patch-30", "mesh_with_border", "mask_cone", "horizons", "three_peaks",
                 "poly2x^2+y^2-0.062500", "polygon_mesh", "holes"}
CONTINUOUS = {"sphere", "sphere966", "larger_sphere", "cylinder", "cube-meshed", "ellipe0.003"}


def _cloud(P):
    c = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(P))
    return c


def self_symmetric(V, F, seed=0) -> tuple[bool, float, float]:
    rng = np.random.default_rng(seed)
    Vn = normalize_unit_sphere(V)
    A = sample_triangles(Vn, F, 4096, rng).points
    B = sample_triangles(Vn, F, 4096, rng).points
    a, b = _cloud(A), _cloud(B)
    tree = o3d.geometry.KDTreeFlann(b)

    def rms(T):
        P = A @ T[:3, :3].T + T[:3, 3]
        d = [np.sqrt(tree.search_knn_vector_3d(p, 1)[2][0]) for p in P[::4]]
        return float(np.sqrt(np.mean(np.square(d))))

    floor = rms(np.eye(4))
    c = A.mean(0)
    _, vec = np.linalg.eigh(np.cov((A - c).T))
    starts = []
    for ax in vec.T:
        for deg in (90, 180, 270, 120, 240, 72, 144, 60, 300):
            starts.append(axis_angle_to_matrix(ax, np.radians(deg)))
    starts += [random_rotation(rng) for _ in range(48)]
    best = np.inf
    crit = o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=50)
    for R in starts:
        T0 = np.eye(4)
        T0[:3, :3] = R
        T0[:3, 3] = c - R @ c
        r = o3d.pipelines.registration.registration_icp(
            a, b, 0.05, T0, o3d.pipelines.registration.TransformationEstimationPointToPoint(), crit)
        T = np.asarray(r.transformation)
        ang = np.degrees(np.arccos(np.clip((np.trace(T[:3, :3]) - 1) / 2, -1, 1)))
        if ang >= 10.0:
            best = min(best, rms(T))
    return bool(best <= 1.25 * floor), best, floor


def main(root: str, only: list[str]) -> int:
    chosen = []
    for p in sorted(Path(root).iterdir()):
        if p.suffix.lower() not in (".off", ".ply", ".stl", ".obj") or (only and p.name not in only):
            continue
        name = p.stem
        why = None
        if p.stat().st_size < MIN_BYTES:
            why = "under 15 kB (a test primitive)"
        elif name in VARIANTS or p.name in VARIANTS:
            why = "a variant of another file's shape"
        elif name in SHARED:
            why = "its shape is among the shared (training) meshes"
        elif name in TEST_SURFACES:
            why = "an open test surface"
        elif name in CONTINUOUS:
            why = "continuous symmetry"
        else:
            V, F = read_mesh(p)
            if len(F) == 0:
                why = "no faces"
            else:
                X = normalize_unit_sphere(V)
                ev = np.sqrt(np.maximum(np.linalg.eigvalsh(np.cov((X - X.mean(0)).T)), 0))
                if ev[0] / ev[2] < 0.05:
                    why = f"flat (principal extents {ev[0] / ev[2]:.3f})"
                else:
                    sym, best, floor = self_symmetric(V, F)
                    if sym:
                        why = f"self-symmetric (RMS {best:.4f} under a rotation ≥ 10°, floor {floor:.4f})"
                    else:
                        print(f"# {name}: nearest self-match {best:.4f} vs floor {floor:.4f}", file=sys.stderr)
        if why is None:
            chosen.append(p.name)
        elif p.stat().st_size >= MIN_BYTES:
            print(f"# left out {p.name}: {why}", file=sys.stderr)
    print("\n".join(chosen))
    print(f"# {len(chosen)} held-out meshes", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2:]))
