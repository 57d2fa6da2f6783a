"""Ray casting against a mesh (Open3D RaycastingScene), and exterior surface samples.
"""

from __future__ import annotations

import numpy as np

from riga.errors import InputError
from riga.geometry.sampling import sample_triangles


class RayScene:
    """An Open3D ``RaycastingScene`` plus the mesh's bounding box (reuse it across scans).

    ``shell_triangles``: the number of leading triangles that are bare room shell
    (floor, ceiling, walls); when > 0, random cameras are made to look at enough
    other geometry (furniture, details) so that views are not bare walls.
    """

    def __init__(self, mesh, shell_triangles: int = 0) -> None:
        import open3d as o3d

        if isinstance(mesh, o3d.geometry.TriangleMesh):
            tmesh = o3d.t.geometry.TriangleMesh.from_legacy(mesh)
            V = np.asarray(mesh.vertices)
        elif isinstance(mesh, o3d.t.geometry.TriangleMesh):
            tmesh = mesh
            V = mesh.vertex.positions.numpy()
        else:
            raise InputError(f"expected an Open3D TriangleMesh, got {type(mesh).__name__}")
        if len(V) == 0:
            raise InputError("cannot ray-cast an empty mesh")
        self.mesh = mesh
        self.shell_triangles = int(shell_triangles)
        self.scene = o3d.t.geometry.RaycastingScene()
        self.scene.add_triangles(tmesh)
        self.bounds = np.stack([V.min(0), V.max(0)])

    def cast(self, origins: np.ndarray, dirs: np.ndarray, ids: bool = False):
        """float32 t_hit (in units of |dir|, inf for a miss), (unit) primitive normals
        and, with ``ids``, the triangle ids."""
        import open3d.core as o3c

        rays = np.empty((len(dirs), 6), dtype=np.float32)
        rays[:, :3] = origins
        rays[:, 3:] = dirs
        ans = self.scene.cast_rays(o3c.Tensor.from_numpy(rays))
        if ids:
            return ans["t_hit"].numpy(), ans["primitive_normals"].numpy(), ans["primitive_ids"].numpy()
        return ans["t_hit"].numpy(), ans["primitive_normals"].numpy()

    def occluded(self, origins: np.ndarray, dirs: np.ndarray, tfar: float = 1.0) -> np.ndarray:
        import open3d.core as o3c

        rays = np.empty((len(dirs), 6), dtype=np.float32)
        rays[:, :3] = origins
        rays[:, 3:] = dirs
        return self.scene.test_occlusions(o3c.Tensor.from_numpy(rays), tnear=0.0, tfar=float(tfar)).numpy().astype(bool)


def as_scene(mesh_or_scene, shell_triangles: int = 0) -> RayScene:
    """A :class:`RayScene` from a legacy/tensor TriangleMesh (or the scene itself)."""
    if isinstance(mesh_or_scene, RayScene):
        return mesh_or_scene
    return RayScene(mesh_or_scene, shell_triangles)


def sample_surface(mesh, n: int, rng: np.random.Generator | int | None = None, exterior_only: bool = True,
                   scene: RayScene | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``n`` points uniformly on a mesh's area with their face normals.

    With ``exterior_only`` points on faces buried inside other solids (united
    primitives) are rejected: a point is kept when at least one of 8 rays from it
    into its normal's hemisphere escapes the mesh.
    """
    rng = np.random.default_rng(rng)
    V = np.asarray(mesh.vertices, dtype=np.float64)
    F = np.asarray(mesh.triangles, dtype=np.int64)
    sc = scene if scene is not None else (as_scene(mesh) if exterior_only else None)
    out_p, out_n, have = [], [], 0
    for _ in range(8):
        m = max(2 * (n - have), 64)
        p, nn, _f = sample_triangles(V, F, m, rng)
        if exterior_only:
            k = 8
            d = rng.standard_normal((m, k, 3))
            d /= np.linalg.norm(d, axis=2, keepdims=True)
            dot = np.einsum("mkj,mj->mk", d, nn)
            d = np.where((dot < 0)[..., None], -d, d) + 0.3 * nn[:, None, :]
            o = np.repeat(p + 1e-4 * nn, k, axis=0)
            th, _ = sc.cast(o, d.reshape(-1, 3))
            keep = (~np.isfinite(th)).reshape(m, k).any(1)
            p, nn = p[keep], nn[keep]
        out_p.append(p)
        out_n.append(nn)
        have += len(p)
        if have >= n:
            break
    P, N = np.concatenate(out_p)[:n], np.concatenate(out_n)[:n]
    if len(P) < n:
        raise InputError(f"could only sample {len(P)} exterior points of {n}")
    return P, N
