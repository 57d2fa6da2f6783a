"""FPFH fused with RIGA's descriptors, and mutual nearest neighbours in the fused space.

Not in the paper (``policies.fpfh_matches.fusion``; docs/presets.md, "FPFH fused with RIGA"). Each
point p of a prepared cloud gets

    f(p) = [ FPFH(p) / ‖FPFH(p)‖ ,  λ · d̂(p) / ‖d̂(p)‖ ]

where d̂(p) is RIGA's node descriptor d̂ interpolated at p from its nearest nodes (the same
inverse-distance weights as the dense descriptors, paper Eq. 10). FPFH describes the 5-voxel
neighbourhood of p; d̂ the node's support area and, through Ψs and the attention, where it lies
in the whole cloud. λ = 0 is FPFH alone; large λ is RIGA's coarse level alone, blurred between
nodes. Matching is exact mutual nearest neighbours by one chunked product (a KD-tree in 65
dimensions degenerates to worse than brute force: 124 s against 7.5 s on a 25 k × 21 k pair
here).
"""

from __future__ import annotations

import torch

from riga.errors import InputError
from riga.model.interpolation import interpolate_descriptors, inverse_distance_weights


def fused_features(fpfh: torch.Tensor, riga: torch.Tensor, weight: float) -> torch.Tensor:
    """(N, 33 + c) features [fpfh/‖fpfh‖, weight · riga/‖riga‖] of fpfh (N, 33) and riga (N, c).

    A zero row (FPFH of an isolated point) stays zero in its block.
    """
    if fpfh.ndim != 2 or riga.ndim != 2 or len(fpfh) != len(riga):
        raise InputError(f"fused features need (N, a) FPFH and (N, b) RIGA rows, got {tuple(fpfh.shape)} and "
                         f"{tuple(riga.shape)}")
    if not weight >= 0:
        raise InputError(f"the RIGA weight of the fused features must be >= 0, got {weight}")
    a = torch.nn.functional.normalize(fpfh.float(), dim=1)
    b = torch.nn.functional.normalize(riga.float(), dim=1)
    return torch.cat([a, float(weight) * b], 1)


def point_node_descriptors(node_proj: torch.Tensor, interp_index: torch.Tensor,
                           interp_distance: torch.Tensor) -> torch.Tensor:
    """(N, c) d̂ at every point: node_proj (N', c) interpolated with interp_index / interp_distance
    (N, k) (a :class:`~riga.model.frame.Frame`'s), by inverse distance."""
    return interpolate_descriptors(node_proj, interp_index, inverse_distance_weights(interp_distance))


def mutual_nearest(fs: torch.Tensor, ft: torch.Tensor, chunk: int = 1024, mutual: bool = True
                   ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Mutual nearest neighbours by Euclidean distance.

    fs: (N, c), ft: (M, c) -> (src rows (K,), tgt rows (K,), ratio (K,)) in source-row order;
    ``ratio`` is Lowe's 1 − d₁/d₂ of each kept source row (0: its two nearest are equally
    near). Exact; memory ``chunk`` × M floats at a time. M < 2 or N = 0 gives no matches.
    ``mutual=False``: every source row with its nearest target row (K = N).
    """
    if fs.ndim != 2 or ft.ndim != 2 or fs.shape[1] != ft.shape[1]:
        raise InputError(f"mutual matches need (N, c) and (M, c) features, got {tuple(fs.shape)} and "
                         f"{tuple(ft.shape)}")
    empty = torch.zeros(0, dtype=torch.long, device=fs.device)
    if len(fs) == 0 or len(ft) < 2:
        return empty, empty, torch.zeros(0, dtype=fs.dtype, device=fs.device)
    bb = (ft * ft).sum(1)
    near = torch.empty(len(fs), 2, dtype=fs.dtype, device=fs.device)
    st = torch.empty(len(fs), dtype=torch.long, device=fs.device)
    col_best = torch.full((len(ft),), float("inf"), dtype=fs.dtype, device=fs.device)
    col_arg = torch.zeros(len(ft), dtype=torch.long, device=fs.device)
    for i in range(0, len(fs), chunk):
        a = fs[i:i + chunk]
        d = torch.addmm(bb[None], a, ft.T, alpha=-2.0)  # ‖b‖² − 2ab
        d.add_((a * a).sum(1)[:, None])  # ‖a − b‖²
        v2, j2 = d.topk(2, dim=1, largest=False)
        near[i:i + chunk], st[i:i + chunk] = v2, j2[:, 0]
        v, j = d.min(0)
        better = v < col_best
        col_best = torch.where(better, v, col_best)
        col_arg = torch.where(better, j + i, col_arg)
    rows = (torch.nonzero(col_arg[st] == torch.arange(len(fs), device=fs.device)).squeeze(1) if mutual
            else torch.arange(len(fs), device=fs.device))
    d1, d2 = near[rows, 0].clamp_min(0).sqrt(), near[rows, 1].clamp_min(0).sqrt()
    ratio = torch.where(d2 > 0, 1.0 - d1 / d2.clamp_min(1e-12), torch.zeros_like(d2))
    return rows, st[rows], ratio


def extra_fpfh_matches(pair, options, voxel: float):
    """(src rows, tgt rows, Lowe ratio) of the ``options.count`` most distinctive mutual matches of
    a :class:`~riga.registration.policies.PosePair`'s prepared clouds (``policies.fpfh_matches``):
    of FPFH alone (:func:`~riga.geometry.fpfh.fpfh_correspondences`) or, with ``options.fusion``
    λ > 0, of FPFH fused with RIGA's d̂, among ``options.points`` points of each cloud when > 0."""
    import numpy as np

    from riga.geometry.fpfh import fpfh_correspondences, fpfh_features, most_distinctive

    sp, tp = pair.source_frame, pair.target_frame
    if options.fusion == 0 and options.points == 0:
        return fpfh_correspondences(sp.points, sp.normals, tp.points, tp.normals, voxel, options.count)
    feats = []
    descs = (pair.source_descriptors, pair.target_descriptors)
    with torch.no_grad():
        for k, (prep, fr, d) in enumerate(zip((sp, tp), pair.frames, descs)):
            dev = d.node_proj.device
            rows = torch.arange(len(prep.points), device=dev)
            if 0 < options.points < len(rows):
                gen = torch.Generator().manual_seed(int(pair.seed) * 2 + k)
                rows = torch.sort(torch.randperm(len(rows), generator=gen)[:options.points]).values.to(dev)
            f = torch.as_tensor(fpfh_features(prep.points, prep.normals, voxel), device=dev)[rows]
            r = point_node_descriptors(d.node_proj, fr.interp_index[rows], fr.interp_distance[rows])
            feats.append((fused_features(f, r, options.fusion), rows.cpu().numpy()))
        si, ti, ratio = (x.cpu().numpy() for x in mutual_nearest(feats[0][0], feats[1][0]))
    return most_distinctive(feats[0][1][si], feats[1][1][ti], ratio.astype(np.float64), options.count)

