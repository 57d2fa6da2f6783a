"""Trajectory errors against reference poses: ATE and relative pose error (RPE).

    .venv/bin/python experiments/lidar/trajectory.py runs/lidar/map/poses.npy [--reference FILE]

* ATE: the RMS of the position errors after the rigid (no scale) alignment of the estimated
  positions onto the reference ones that minimises it (Umeyama / Horn), metres; also the
  rotation RMS under the same alignment, degrees.
* RPE at a step of Δ scans: for every k, the motion from scan k to k + Δ estimated against
  the reference one, E = inv(Q_k⁻¹ Q_{k+Δ}) (P_k⁻¹ P_{k+Δ}); RMS of its translation (m) and
  mean of its rotation angle (°); Δ = 1 (sequential) and Δ = 10.

Poses are scan-to-world 4×4 (``riga map``'s poses.npy: scan -> map frame of scan 0; the
reference: T_world_lidar of ``poses_lidar_to_world.txt``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402


def rigid_alignment(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """(4, 4) T minimising Σ‖T x_k − y_k‖² for (n, 3) X, Y (no scale)."""
    mx, my = X.mean(0), Y.mean(0)
    U, _, Vt = np.linalg.svd((Y - my).T @ (X - mx))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    R = U @ D @ Vt
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, my - R @ mx
    return T


def _angle(R: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip((np.trace(R, axis1=-2, axis2=-1) - 1) / 2, -1, 1)))


def ate(P: np.ndarray, Q: np.ndarray) -> dict:
    """ATE of estimated poses P (n, 4, 4) against reference Q (n, 4, 4)."""
    A = rigid_alignment(P[:, :3, 3], Q[:, :3, 3])
    Pa = A @ P
    e = np.linalg.norm(Pa[:, :3, 3] - Q[:, :3, 3], axis=1)
    r = _angle(np.einsum("nji,njk->nik", Q[:, :3, :3], Pa[:, :3, :3]))
    return {"ate_rmse_m": float(np.sqrt(np.mean(e ** 2))), "ate_max_m": float(e.max()),
            "ate_rot_rmse_deg": float(np.sqrt(np.mean(r ** 2)))}


def rpe(P: np.ndarray, Q: np.ndarray, step: int = 1) -> dict:
    """RPE at ``step`` of estimated P (n, 4, 4) against reference Q."""
    inv = np.linalg.inv
    E = np.stack([inv(inv(Q[k]) @ Q[k + step]) @ (inv(P[k]) @ P[k + step]) for k in range(len(P) - step)])
    t = np.linalg.norm(E[:, :3, 3], axis=1)
    a = _angle(E[:, :3, :3])
    return {f"rpe{step}_trans_rmse_m": float(np.sqrt(np.mean(t ** 2))), f"rpe{step}_rot_mean_deg": float(a.mean()),
            f"rpe{step}_trans_max_m": float(t.max()), f"rpe{step}_rot_max_deg": float(a.max())}


def errors(P: np.ndarray, Q: np.ndarray) -> dict:
    return {**ate(P, Q), **rpe(P, Q, 1), **rpe(P, Q, 10)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("poses", help="(n, 4, 4) .npy of scan-to-world poses")
    ap.add_argument("--reference", default=None, help="default: the BALM poses file")
    a = ap.parse_args()
    P = np.load(a.poses)
    Q = common.balm().poses if a.reference is None else np.load(a.reference)
    print(json.dumps(errors(P, Q), indent=1))


if __name__ == "__main__":
    main()
