"""Scene maps from many scans: pairwise edges (:mod:`.edges`), Open3D's pose graph with line
processes (:mod:`.posegraph`), outputs and the top-down picture (:mod:`.output`), ``riga map`` (:mod:`.run`).

The names below load on first use (PEP 562), so the parser's :mod:`.options` imports no NumPy."""

from riga.lazy import lazy_names

_LAZY = {name: "riga.mapping.posegraph"
         for name in ("Edge", "PoseGraphResult", "optimize_pose_graph", "absolute_trajectory_error")}

__all__ = ["Edge", "PoseGraphResult", "optimize_pose_graph", "absolute_trajectory_error"]


__getattr__, __dir__ = lazy_names(__name__, _LAZY, globals())
