"""Object pairs of many shapes under the ModelNet / PRNet protocol: the ``synthetic-shapes`` data kind.

Pair i draws its shape from ``SeedSequence([seed, i])``: a mesh file of ``meshes`` with
probability ``mesh_share``, else a procedural shape (:func:`~riga.data.synthetic.shapes.make_shape`
by ``shares``). The shape's exterior surface is sampled (faces buried in a union are culled),
and the pair is made by :func:`~riga.data.modelnet.make_modelnet_pair` exactly as the ModelNet
benchmarks make theirs (1,024 points, 768 kept nearest a far viewpoint, clipped Gaussian
noise, Euler angles in [0, θ], translation U(−0.5, 0.5)), so training and evaluation share one
protocol.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Iterator, Sequence

import numpy as np

from riga.data.pair import RegistrationPair
from riga.errors import InputError

DEFAULT_PROTOCOL = {"max_angle_deg": 180.0, "noise": True, "rng": "generator"}


@functools.lru_cache(maxsize=64)
def _mesh_scene(path: str):
    """(unit-sphere mesh, its ray scene) of a mesh file, read once per process."""
    from riga.data.synthetic.objects import load_mesh_file
    from riga.data.synthetic.raycast import as_scene

    mesh = load_mesh_file(path, normalize=True)
    return mesh, as_scene(mesh)


class ShapePairs:
    """A lazy, indexable set of object pairs over procedural shapes and mesh files.

    Args:
        n: number of pairs; ``pairs[i]`` is deterministic in (seed, i).
        seed: base seed.
        root: folder the relative paths of ``meshes`` are read from (default: riga's data root).
        meshes: mesh files (.obj/.off/.ply/.stl) to draw shapes from.
        mesh_share: probability that a pair's shape is one of ``meshes`` (0 without meshes).
        shares: ``{family: share}`` of the procedural shapes (``riga.data.synthetic.shapes``).
        protocol: :class:`~riga.data.modelnet.ModelNetProtocol` fields (default: noise, [0, 180°]).
        exterior_only: sample only the surface seen from outside (True), as a scanner would.
    """

    def __init__(self, n: int = 1000, seed: int = 0, root: str | Path | None = None,
                 meshes: Sequence[str] = (), mesh_share: float = 0.0, shares: dict | None = None,
                 protocol: dict | None = None, exterior_only: bool = True) -> None:
        from riga.data.modelnet import ModelNetProtocol
        from riga.data.synthetic.shapes import shape_shares

        if n < 0:
            raise InputError(f"n must be >= 0, got {n}")
        if not 0.0 <= float(mesh_share) <= 1.0:
            raise InputError(f"mesh_share must be in [0, 1], got {mesh_share}")
        if float(mesh_share) > 0 and not meshes:
            raise InputError("mesh_share > 0 needs meshes: a list of mesh files")
        base = Path(root) if root is not None else None
        if base is None and meshes:
            from riga.paths import data_root

            base = data_root()
        self.paths = [str(Path(m) if Path(m).is_absolute() else base / m) for m in meshes]
        for p in self.paths:
            if not Path(p).is_file():
                raise InputError(f"mesh file not found: {p}")
        self.n, self.seed, self.mesh_share = int(n), int(seed), float(mesh_share)
        self.kinds, self.p = shape_shares(shares)
        self.protocol = ModelNetProtocol(**{**DEFAULT_PROTOCOL, **(protocol or {})})
        self.exterior_only = bool(exterior_only)

    def __len__(self) -> int:
        return self.n

    def shape(self, i: int):
        """(mesh, ray scene or None, name) of pair i's shape."""
        from riga.data.synthetic.raycast import as_scene
        from riga.data.synthetic.shapes import make_shape

        rng = np.random.default_rng(np.random.SeedSequence([self.seed, int(i), 0x5A]))
        if self.paths and rng.random() < self.mesh_share:
            k = int(rng.integers(len(self.paths)))
            mesh, scene = _mesh_scene(self.paths[k])
            return mesh, scene, Path(self.paths[k]).stem
        kind = self.kinds[int(rng.choice(len(self.kinds), p=self.p))]
        mesh, _ = make_shape(rng, kind=kind)
        return mesh, as_scene(mesh), kind

    def __getitem__(self, i: int) -> RegistrationPair:
        from riga.data.modelnet import make_modelnet_pair
        from riga.data.synthetic.raycast import sample_surface

        if not isinstance(i, (int, np.integer)):
            raise TypeError("ShapePairs indices must be integers")
        i = int(i)
        if i < 0:
            i += self.n
        if not 0 <= i < self.n:
            raise IndexError(i)
        mesh, scene, name = self.shape(i)
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, i, 0x9B]))
        P, _ = sample_surface(mesh, self.protocol.num_points, rng, exterior_only=self.exterior_only, scene=scene)
        pair = make_modelnet_pair(P, rng, self.protocol, name=f"shapes-{self.seed}-{i}-{name}",
                                  meta={"shape": name, "index": i, "dataset": "synthetic-shapes"})
        return pair

    def __iter__(self) -> Iterator[RegistrationPair]:
        for i in range(self.n):
            yield self[i]
