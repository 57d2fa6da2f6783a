"""Scene maps from many scans: pairwise edges (:mod:`.edges`), Open3D's pose graph with line
processes (:mod:`.posegraph`), outputs and the top-down picture (:mod:`.output`), ``riga map`` (:mod:`.run`).

The names below load on first use (PEP 562), so the parser's :mod:`.options` imports no NumPy."""

_LAZY = {name: "riga.mapping.posegraph"
         for name in ("Edge", "PoseGraphResult", "optimize_pose_graph", "absolute_trajectory_error")}

__all__ = ["Edge", "PoseGraphResult", "optimize_pose_graph", "absolute_trajectory_error"]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'riga.mapping' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
