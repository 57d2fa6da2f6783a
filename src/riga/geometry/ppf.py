"""Point pair features and the two PPF signatures of RIGA (paper Eq. 1–3 and 6).

All functions are pure PyTorch, batched, and follow the input's dtype and device.
"""

from __future__ import annotations

import torch

from riga.errors import InputError


def vector_angle(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """∠(a, b) = atan2(‖a × b‖, a · b) (paper Eq. 3), in [0, π].

    Args:
        a, b: (..., 3).
    Returns:
        (...,) angles. atan2(0, 0) = 0, so a zero vector (a point paired with itself)
        gives 0, never NaN.
    """
    cross = torch.linalg.cross(a, b, dim=-1)
    return torch.atan2(torch.linalg.vector_norm(cross, dim=-1), (a * b).sum(-1))


def sign_free_features(ppf: torch.Tensor) -> torch.Tensor:
    """PPFs that no normal's sign can change: (‖d‖, θ1, θ2, θ12) -> (‖d‖, θ1', θ2', θ12', c).

    Flipping n_i turns θ1 and θ12 into π − θ; flipping n_u turns θ2 and θ12. Each angle is
    folded to θ' = min(θ, π − θ) ∈ [0, π/2], and c = cos θ1 · cos θ2 · cos θ12 keeps what the
    folding drops and no flip changes: how the two normals twist relative to each other about
    d (two pairs with equal folded angles can differ there). Together they are complete:
    where no cosine is 0, two PPFs with equal features differ only by the signs of their
    normals. (A ridge and a valley are one surface seen from its two sides, so no sign-free
    feature can tell them apart.)

    Args:
        ppf: (..., 4) from :func:`point_pair_features`.
    Returns:
        (..., 5).
    """
    ang = ppf[..., 1:]
    folded = torch.minimum(ang, torch.pi - ang)
    c = torch.cos(ang).prod(-1, keepdim=True)
    return torch.cat([ppf[..., :1], folded, c], dim=-1)


def point_pair_features(
    ref_points: torch.Tensor, ref_normals: torch.Tensor, points: torch.Tensor, normals: torch.Tensor
) -> torch.Tensor:
    """ξ(x_u, n_u | x_i, n_i) = (‖d‖, ∠(n_i, d), ∠(n_u, d), ∠(n_i, n_u)) with d = x_u − x_i (Eq. 2).

    Args:
        ref_points, ref_normals: (..., 3) the reference point x_i and its normal (broadcast).
        points, normals: (..., 3) the paired points x_u and normals.
    Returns:
        (..., 4): distance in the points' units, then three angles in [0, π].

    Coincident pairs (‖d‖ within 64 ulps of the coordinates' magnitude, e.g. a point paired
    with itself after a rotation rounded differently) get d = 0 exactly, so the two angles
    that involve d are atan2(0, 0) = 0 rather than the direction of rounding noise.
    """
    d = points - ref_points
    dist = torch.linalg.vector_norm(d, dim=-1)
    scale = torch.linalg.vector_norm(points, dim=-1) + torch.linalg.vector_norm(ref_points, dim=-1)
    same = dist <= 64 * torch.finfo(d.dtype).eps * scale
    d = d.masked_fill(same.unsqueeze(-1), 0.0)
    dist = dist.masked_fill(same, 0.0)
    return torch.stack(
        [
            dist,
            vector_angle(ref_normals, d),
            vector_angle(normals, d),
            vector_angle(ref_normals, normals),
        ],
        dim=-1,
    )


def local_ppf_signature(
    points: torch.Tensor, normals: torch.Tensor, node_index: torch.Tensor, support_index: torch.Tensor
) -> torch.Tensor:
    """Local PPF signature S_l of every node over its support area (Eq. 1).

    Args:
        points, normals: (N, 3).
        node_index: (N',) rows of the nodes.
        support_index: (N', K) rows of each node's support area.
    Returns:
        (N', K, 4) PPFs of the support points w.r.t. their node.
    """
    p_ref = points[node_index].unsqueeze(1)
    n_ref = normals[node_index].unsqueeze(1)
    return point_pair_features(p_ref, n_ref, points[support_index], normals[support_index])


def global_partner_index(num_nodes: int, num_partners: int | None, device=None) -> torch.Tensor:
    """Which nodes enter each node's global signature.

    ``None`` (the paper): all other nodes, j ≠ i, giving (N', N'−1). An integer M: the
    first M + 1 nodes of the farthest-point order, minus the node itself (or minus the
    last of them when the node is not among them), giving (N', M). FPS order is
    invariant, so this cheaper signature stays rotation invariant, and an FPS prefix is
    spread over the whole frame, so it stays global.
    """
    n = num_nodes
    if num_partners is None or num_partners >= n - 1:
        base = torch.arange(n - 1, device=device)
        rows = torch.arange(n, device=device).unsqueeze(1)
        return base.unsqueeze(0) + (base.unsqueeze(0) >= rows).long()
    m = int(num_partners)
    base = torch.arange(m, device=device).unsqueeze(0).expand(n, m)
    rows = torch.arange(n, device=device).unsqueeze(1)
    # node i < m+1 is an anchor: skip it; others take anchors 0..m-1
    return torch.where(rows <= m, base + (base >= rows).long(), base)


def nearest_partner_index(node_points: torch.Tensor, k: int) -> torch.Tensor:
    """(N', k) long: each node's ``k`` nearest other nodes by Euclidean distance (node_points
    (N', 3)), nearest first. Distances are invariant to rigid motion, so the partner sets are
    too (up to exact ties). Unlike an FPS prefix the context is local, so two fragments that
    overlap little give the nodes they share similar partner sets."""
    n = len(node_points)
    if not 1 <= k <= n - 1:
        raise InputError(f"nearest partners need 1 <= k <= {n - 1} (nodes - 1), got {k}")
    d = torch.cdist(node_points, node_points)
    d.fill_diagonal_(float("inf"))
    return torch.topk(d, k, dim=1, largest=False).indices


def global_ppf_signature(
    node_points: torch.Tensor, node_normals: torch.Tensor, partner_index: torch.Tensor
) -> torch.Tensor:
    """Global PPF signature S_g of every node w.r.t. its partner nodes (Eq. 6).

    Args:
        node_points, node_normals: (N', 3).
        partner_index: (N', M) node indices, from :func:`global_partner_index`.
    Returns:
        (N', M, 4) PPFs of the partner nodes w.r.t. each node.
    """
    return point_pair_features(
        node_points.unsqueeze(1),
        node_normals.unsqueeze(1),
        node_points[partner_index],
        node_normals[partner_index],
    )
