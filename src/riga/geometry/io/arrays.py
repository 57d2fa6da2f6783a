"""Binary arrays: NumPy ``.npy``, torch-saved ``.pth`` (3DMatch fragments) and KITTI
velodyne ``.bin``.

``.npy`` is read with ``allow_pickle=False`` after its header's shape is checked
against the bytes that follow it (``np.load`` alone reads the header's count and
ignores the rest, so a header that understates the data would drop points).
``.pth`` is loaded with ``torch.load(weights_only=True)`` and only NumPy's
array-reconstruction globals allowed, so no arbitrary object is ever unpickled.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np

from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.io._base import finish, first_line, read_head, split_array


def load_npy(path: Path, label: str, use_file_normals: bool, extra: dict) -> PointCloud:
    xyz, normals = split_array(read_npy(path, label), label, allow_wide=True)
    return finish(label, xyz, normals=normals if use_file_normals else None, extra=extra)


def load_pth(path: Path, label: str, use_file_normals: bool, extra: dict) -> PointCloud:
    xyz, normals = split_array(read_pth(path, label), label, allow_wide=True)
    return finish(label, xyz, normals=normals if use_file_normals else None, extra=extra)


def load_kitti_bin(path: Path, label: str, extra: dict) -> PointCloud:
    """KITTI velodyne: float32 records ``x y z reflectance``; reflectance in ``extra["intensity"]``."""
    size = path.stat().st_size
    if size % 16:
        raise InputError(
            f"could not read {label}: size {size} bytes is not a multiple of 16 "
            "(KITTI .bin holds float32 x, y, z, reflectance records); truncated or not a KITTI scan"
        )
    data = np.fromfile(path, dtype="<f4").reshape(-1, 4)
    extra["intensity"] = data[:, 3].astype(np.float64)
    return finish(label, data[:, :3].astype(np.float64), extra=extra)


def read_npy(path: Path, label: str) -> np.ndarray:
    """The array of a ``.npy`` file whose header accounts for exactly its data."""
    magic = read_head(path, 6)
    if magic.startswith(b"PK\x03\x04"):
        raise InputError(f"could not read {label}: expected one array (.npy), found an .npz archive")
    if magic != b"\x93NUMPY":
        raise InputError(f"could not read {label}: not a .npy file (no NumPy header)")
    _check_npy_size(path, label)
    try:
        arr = np.load(path, allow_pickle=False)
    except ValueError as exc:
        msg = first_line(exc)
        if "pickle" in msg.lower():
            raise InputError(f"could not read {label}: it holds pickled Python objects, which riga does not load") from exc
        raise InputError(f"could not read {label}: not a valid .npy file ({msg})") from exc
    except (OSError, EOFError) as exc:
        raise InputError(f"could not read {label}: not a valid .npy file ({first_line(exc)})") from exc
    if not isinstance(arr, np.ndarray):  # pragma: no cover - the magic check rules archives out
        close = getattr(arr, "close", None)
        if close is not None:
            close()
        raise InputError(f"could not read {label}: expected one array (.npy), found an .npz archive")
    return arr


def _check_npy_size(path: Path, label: str) -> None:
    """Refuse a header whose shape does not account for exactly the bytes after it."""
    fmt = np.lib.format
    with open(path, "rb") as fh:
        try:
            version = fmt.read_magic(fh)
            # version 3 is version 2 with UTF-8 field names: the same layout, the same sizes
            read = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
            shape, _, dtype = read(fh)
        except (ValueError, OSError, EOFError, SyntaxError, TypeError) as exc:
            raise InputError(f"could not read {label}: not a valid .npy file ({first_line(exc)})") from None
        offset = fh.tell()
        size = fh.seek(0, 2)
    if dtype.hasobject:
        return  # pickled objects: np.load refuses them with its own message
    need = int(np.prod(shape, dtype=object)) * dtype.itemsize
    have = size - offset
    if have != need:
        what = "the file is truncated" if have < need else "the file holds more data than its header declares"
        raise InputError(
            f"could not read {label}: {what} (its header declares shape {tuple(shape)} of {dtype} "
            f"({need} bytes), the file holds {have} bytes of data)"
        )


def _numpy_safe_globals() -> list:
    """The only globals a .pth point array may refer to: NumPy's array rebuilders.

    ``torch.load(weights_only=True)`` refuses every other global, so a file that
    names any other class or function (an exploit, a custom object) fails to load.
    """
    try:
        from numpy._core import multiarray as _ma  # NumPy >= 2
    except ImportError:  # pragma: no cover - NumPy 1.x
        from numpy.core import multiarray as _ma  # type: ignore[no-redef]
    allowed: list = [
        (_ma._reconstruct, "numpy.core.multiarray._reconstruct"),
        (_ma._reconstruct, "numpy._core.multiarray._reconstruct"),
        np.ndarray,
        np.dtype,
    ]
    dtypes = getattr(np, "dtypes", None)
    if dtypes is not None:
        for cls in (
            "Float16DType", "Float32DType", "Float64DType",
            "Int8DType", "Int16DType", "Int32DType", "Int64DType",
            "UInt8DType", "UInt16DType", "UInt32DType", "UInt64DType",
        ):  # fmt: skip
            obj = getattr(dtypes, cls, None)
            if obj is not None:
                allowed.append(obj)
    return allowed


def read_pth(path: Path, label: str) -> np.ndarray:
    """A torch-saved array, loaded without arbitrary unpickling."""
    try:
        import torch
    except ImportError as exc:  # pragma: no cover - torch is a dependency
        raise InputError(f"reading {label} needs torch, which is not installed") from exc
    try:
        with torch.serialization.safe_globals(_numpy_safe_globals()), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            payload = torch.load(str(path), weights_only=True, map_location="cpu")
    except Exception as exc:
        msg = str(exc)
        m = re.search(r"Unsupported global: GLOBAL (\S+)", msg) or re.search(r"but got (<class '[^']+'>)", msg)
        if m:
            raise InputError(
                f"could not read {label}: it refers to {m.group(1)}, which riga does not load "
                "(a .pth point file may hold only a NumPy array or a torch tensor)"
            ) from exc
        detail = first_line(exc)
        if "weights_only" in msg or "Weights only load failed" in msg:  # torch's advice to unpickle: never give it
            raise InputError(
                f"could not read {label}: it holds Python objects other than a NumPy array or tensor, "
                "which riga does not load"
            ) from None
        raise InputError(f"could not read {label}: not a valid torch-saved file ({type(exc).__name__}: {detail})") from None
    if isinstance(payload, torch.Tensor):
        if payload.layout != torch.strided:
            raise InputError(f"could not read {label}: it holds a sparse tensor ({payload.layout}); "
                             "expected a dense (N, 3) array or tensor")
        tensor = payload.detach().cpu()
        if tensor.is_floating_point() and tensor.dtype not in (torch.float16, torch.float32, torch.float64):
            tensor = tensor.to(torch.float64)
        try:
            return tensor.numpy()
        except (TypeError, RuntimeError) as exc:
            raise InputError(f"could not read {label}: tensor of dtype {tensor.dtype} is not supported") from exc
    if isinstance(payload, np.ndarray):
        return payload
    raise InputError(
        f"could not read {label}: it holds an object of type {type(payload).__name__}, "
        "expected an (N, 3) array or tensor"
    )
