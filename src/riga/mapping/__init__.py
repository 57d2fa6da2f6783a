"""Scene maps from many scans: pairwise edges (:mod:`.edges`), Open3D's pose graph with line
processes (:mod:`.posegraph`), outputs and the top-down picture (:mod:`.output`), ``riga map`` (:mod:`.run`)."""

from riga.mapping.posegraph import Edge, PoseGraphResult, absolute_trajectory_error, optimize_pose_graph

__all__ = ["Edge", "PoseGraphResult", "optimize_pose_graph", "absolute_trajectory_error"]
