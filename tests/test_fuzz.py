"""Property-based fuzzing (hypothesis) of every reader, the CLI options and config YAMLs.

The property everywhere: a reader returns exactly the points its file holds or raises
RigaError; a command exits 0 or 2 with one line, never a traceback. Budget: the whole
module stays well under 3 minutes on 2 cores (max_examples below, no deadlines: CI
machines are shared).
"""

from __future__ import annotations

import importlib.util
import io
import warnings
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402

import hostile_files as hf  # noqa: E402
from riga.errors import RigaError  # noqa: E402
from riga.geometry.io import SUPPORTED_EXTENSIONS, load_cloud  # noqa: E402

FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
FEW = settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
POINTS = hf.CLOUD[:200]


def _load(path: Path):
    """load_cloud, with RigaError as None; any other exception propagates (a failure)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return load_cloud(path)
        except RigaError:
            return None


def _valid_files(d: Path) -> dict[str, tuple[bytes, np.ndarray]]:
    """One valid file per format: (bytes, the exact points riga must return)."""
    import torch

    out: dict[str, tuple[bytes, np.ndarray]] = {}
    f32 = POINTS.astype(np.float32).astype(np.float64)
    for kind in ("ascii", "binary", "binary_compressed"):
        p = hf.write_pcd(d / f"{kind}.pcd", POINTS, kind)
        out[f"pcd-{kind}"] = (p.read_bytes(), np.loadtxt(io.StringIO(p.read_text().split("DATA ascii\n")[1]))
                              if kind == "ascii" else f32)
    out["ply-binary"] = (hf.write_ply(d / "b.ply", POINTS).read_bytes(), f32)
    p = hf.write_ply(d / "a.ply", POINTS, ascii=True)
    out["ply-ascii"] = (p.read_bytes(), np.round(POINTS, 6).astype(np.float32).astype(np.float64))  # declared float
    b = io.BytesIO()
    np.save(b, POINTS)
    out["npy"] = (b.getvalue(), POINTS)
    b = io.BytesIO()
    torch.save(torch.from_numpy(POINTS), b)
    out["pth"] = (b.getvalue(), POINTS)
    out["bin"] = (np.hstack([POINTS, np.ones((len(POINTS), 1))]).astype("<f4").tobytes(), f32)
    out["xyz"] = ("".join(f"{float(x)!r} {float(y)!r} {float(z)!r}\n" for x, y, z in POINTS).encode(), POINTS)
    return out | _survey_files(d)


def _survey_files(d: Path) -> dict[str, tuple[bytes, np.ndarray]]:
    """LAS / LAZ (scale 1 mm) and E57 (single floats, under a pose), where laspy / pye57 are installed."""
    out: dict[str, tuple[bytes, np.ndarray]] = {}
    try:
        import laspy
    except ImportError:
        laspy = None
    if laspy is not None:
        mm = np.round(POINTS * 1000) / 1000
        for ext in ("las", "laz"):
            h = laspy.LasHeader(point_format=1, version="1.2")
            h.scales, h.offsets = [0.001] * 3, [0.0] * 3
            las = laspy.LasData(h)
            las.x, las.y, las.z = POINTS.T
            las.write(str(d / f"s.{ext}"))
            read = laspy.read(str(d / f"s.{ext}"))
            out[ext] = ((d / f"s.{ext}").read_bytes(), np.stack([read.x, read.y, read.z], axis=1))
            assert np.abs(out[ext][1] - mm).max() < 1e-9
    try:
        import pye57
    except ImportError:
        return out
    e = pye57.E57(str(d / "s.e57"), mode="w")  # pose: a half turn about x, then a shift
    e.write_scan_raw({"cartesianX": POINTS[:, 0], "cartesianY": POINTS[:, 1], "cartesianZ": POINTS[:, 2]},
                     rotation=np.array([0.0, 1.0, 0.0, 0.0]), translation=np.array([1.0, 2.0, 3.0]))
    e.close()
    f32 = POINTS.astype(np.float32).astype(np.float64)
    out["e57"] = ((d / "s.e57").read_bytes(), f32 * [1, -1, -1] + [1.0, 2.0, 3.0])
    return out


EXT = {"pcd-ascii": ".pcd", "pcd-binary": ".pcd", "pcd-binary_compressed": ".pcd", "ply-binary": ".ply",
       "ply-ascii": ".ply", "npy": ".npy", "pth": ".pth", "bin": ".bin", "xyz": ".xyz", "las": ".las",
       "laz": ".laz", "e57": ".e57"}
COUNTED = {"pcd-ascii", "pcd-binary", "pcd-binary_compressed", "ply-binary", "ply-ascii", "npy", "pth", "las",
           "laz", "e57"}
_SURVEY = {"las": "laspy", "laz": "laspy", "e57": "pye57"}
NAMES = sorted(k for k in EXT if k not in _SURVEY or importlib.util.find_spec(_SURVEY[k]))  # installed readers


@pytest.fixture(scope="module")
def valid(tmp_path_factory):
    return _valid_files(tmp_path_factory.mktemp("valid"))


def test_valid_files_give_exactly_their_points(valid, tmp_path):
    for name, (raw, expected) in valid.items():
        p = tmp_path / f"v{EXT[name]}"
        p.write_bytes(raw)
        c = _load(p)
        assert c is not None, name
        np.testing.assert_allclose(c.points, expected, rtol=0, atol=1e-12, err_msg=name)


@FUZZ
@given(ext=st.sampled_from(SUPPORTED_EXTENSIONS), data=st.binary(min_size=1, max_size=2048))
def test_random_bytes_are_refused_or_read(tmp_path_factory, ext, data):
    p = tmp_path_factory.mktemp("rb") / f"f{ext}"
    p.write_bytes(data)
    c = _load(p)
    if c is not None:  # a few random byte strings are valid text / binary clouds
        assert np.isfinite(c.points).all() and c.points.shape[1] == 3


@FUZZ
@given(name=st.sampled_from(NAMES), cut=st.floats(0.0, 1.0, exclude_max=True))
def test_truncations_are_refused_or_exact(valid, tmp_path_factory, name, cut):
    raw, expected = valid[name]
    n = int(len(raw) * cut)
    p = tmp_path_factory.mktemp("tr") / f"t{EXT[name]}"
    p.write_bytes(raw[:n])
    c = _load(p)
    if c is None:
        return
    if name in COUNTED:  # the header counts the points: a shorter file cannot be whole
        pytest.fail(f"{name} cut to {n} of {len(raw)} bytes was accepted with {len(c)} points")
    # count-free formats: KITTI bin gives the whole records there are; text gives its rows,
    # the last one as its (possibly cut) digits say
    whole = len(c) if name == "bin" else len(c) - 1
    np.testing.assert_allclose(c.points[:whole], expected[:whole], rtol=0, atol=1e-12)
    if name == "xyz":
        last = raw[:n].decode().splitlines()[-1].split()
        np.testing.assert_array_equal(c.points[-1], [float(v) for v in last[:3]])


@FUZZ
@given(name=st.sampled_from(NAMES), pos=st.floats(0.0, 1.0, exclude_max=True), byte=st.integers(0, 255))
def test_flipped_bytes_never_crash(valid, tmp_path_factory, name, pos, byte):
    raw = bytearray(valid[name][0])
    raw[int(len(raw) * pos)] = byte
    p = tmp_path_factory.mktemp("fl") / f"f{EXT[name]}"
    p.write_bytes(bytes(raw))
    c = _load(p)
    if c is not None:
        assert np.isfinite(c.points).all() and len(c) <= len(POINTS)


@FUZZ
@given(kind=st.sampled_from(["ascii", "binary", "binary_compressed"]), declared=st.integers(0, 1000))
def test_pcd_lying_points_are_refused(valid, tmp_path_factory, kind, declared):
    raw, expected = valid[f"pcd-{kind}"]
    text = raw.replace(b"WIDTH 200", b"WIDTH %d" % declared).replace(b"POINTS 200", b"POINTS %d" % declared)
    p = tmp_path_factory.mktemp("lp") / "l.pcd"
    p.write_bytes(text)
    c = _load(p)
    if declared == len(POINTS):
        np.testing.assert_allclose(c.points, expected, rtol=0, atol=1e-12)
    else:
        assert c is None, f"POINTS {declared} for {len(POINTS)} points accepted"


@FUZZ
@given(ascii_=st.booleans(), declared=st.integers(0, 1000), extra=st.sampled_from(["", "float w", "uchar w"]))
def test_ply_lying_vertex_count_is_refused(valid, tmp_path_factory, ascii_, declared, extra):
    raw = valid["ply-ascii" if ascii_ else "ply-binary"][0]
    text = raw.replace(b"element vertex 200", b"element vertex %d" % declared)
    if extra:
        text = text.replace(b"property float z\n", b"property float z\nproperty " + extra.encode() + b"\n")
    p = tmp_path_factory.mktemp("lv") / "l.ply"
    p.write_bytes(text)
    c = _load(p)
    if declared == len(POINTS) and not extra:
        assert c is not None and len(c) == len(POINTS)
    elif not (ascii_ and extra == "" and declared == len(POINTS)):
        # a wrong count, or a property the data lacks: the bytes cannot line up
        assert c is None, f"declared {declared}, extra {extra!r}: accepted {len(c)} points"


@FUZZ
@given(arr=hnp.arrays(dtype=st.one_of(hnp.floating_dtypes(), hnp.integer_dtypes(), hnp.boolean_dtypes(),
                                      hnp.complex_number_dtypes()),
                      shape=hnp.array_shapes(min_dims=1, max_dims=3, min_side=0, max_side=8)))
def test_npy_dtypes_and_shapes(tmp_path_factory, arr):
    p = tmp_path_factory.mktemp("np") / "a.npy"
    np.save(p, arr)
    c = _load(p)
    ok_shape = arr.ndim == 2 and (arr.shape[1] == 3 or arr.shape[1] >= 6) and arr.shape[0] > 0
    ok_dtype = arr.dtype.kind in "iuf"
    if not (ok_shape and ok_dtype):
        assert c is None
        return
    finite = np.isfinite(arr[:, :3].astype(np.float64)).all(axis=1)
    if not finite.any():
        assert c is None
    else:
        np.testing.assert_array_equal(c.points, arr[finite, :3].astype(np.float64))


# ------------------------------------------------------------------------------ CLI and YAML


class _Started(Exception):
    """Raised where real work would start: every check has passed."""


def _run_cli(argv, monkeypatch, capsys):
    from riga.cli import main

    saved = warnings.showwarning, list(warnings.filters)
    try:
        code = main(argv)
    except _Started:
        code = None
    except SystemExit as e:  # argparse: exit 2 with its usage line
        code = e.code
    finally:
        warnings.showwarning, warnings.filters[:] = saved[0], saved[1]
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    return code, err


_num = st.one_of(st.integers(-(2**40), 2**40), st.floats(allow_nan=True, allow_infinity=True),
                 st.sampled_from(["abc", "", "1e999", "-0", "0x10"]))


@FEW
@given(seed=_num, voxel=_num, tsne=_num, estimator=st.sampled_from(["ransac", "lgr", "svd", "foo"]),
       sensor=st.lists(_num, min_size=3, max_size=3))
def test_cli_register_options(tmp_path_factory, monkeypatch, capsys, seed, voxel, tsne, estimator, sensor):
    from riga.pipeline import Registrator

    d = tmp_path_factory.mktemp("cli")
    np.save(d / "c.npy", POINTS)
    monkeypatch.setattr(Registrator, "prepare", lambda *a, **k: (_ for _ in ()).throw(_Started()))
    argv = ["register", str(d / "c.npy"), str(d / "c.npy"), "--preset", "object", "--weights", "none",
            "--seed", str(seed), "--voxel-size", str(voxel), "--estimator", estimator,
            "--source-sensor", *map(str, sensor)]
    code, err = _run_cli(argv, monkeypatch, capsys)
    assert code in (None, 2), (code, err)
    if code == 2 and not err.startswith("usage:"):
        assert len([ln for ln in err.splitlines() if ln.startswith("riga: error:")]) == 1, err


_values = st.one_of(st.none(), st.booleans(), st.integers(-5, 10**6), st.floats(allow_nan=True),
                    st.text(max_size=5), st.lists(st.integers(-2, 64), max_size=3))
_keys = {"sampling": ["voxel_size", "num_nodes", "support_radius", "support_points", "vicinity_points",
                      "global_partners", "normal_k", "min_points", "max_points", "normal_orientation"],
         "network": ["descriptor_dim", "pointnet_widths", "num_blocks", "num_heads", "local_distance_scale"],
         "training": ["learning_rate", "epochs", "batch_size", "train_node_pairs", "seed", "lr_decay"],
         "data": ["train_pairs", "val_pairs", "seed", "kind"],
         "run": ["max_steps", "num_workers", "checkpoint_every", "device", "dtype", "grad_clip"]}


@pytest.mark.slow
@FEW
@given(section=st.sampled_from(sorted(_keys)), data=st.data())
def test_train_yaml_values(tmp_path_factory, monkeypatch, capsys, section, data):
    import yaml

    import riga.training.datasets as datasets

    key = data.draw(st.sampled_from(_keys[section]))
    value = data.draw(_values)
    d = tmp_path_factory.mktemp("yaml")
    text = (Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "train-tiny.yaml").read_text()
    cfg = yaml.safe_load(text)
    cfg.setdefault(section, {})[key] = value
    (d / "t.yaml").write_text(yaml.safe_dump(cfg))
    monkeypatch.setattr(datasets, "build_datasets", lambda *a, **k: (_ for _ in ()).throw(_Started()))
    code, err = _run_cli(["train", "--config", str(d / "t.yaml"), "--out", str(d / "run")], monkeypatch, capsys)
    assert code in (None, 2), (code, err)
    if code == 2:
        assert len(err.strip().splitlines()) == 1, err


@FEW
@given(text=st.one_of(st.text(max_size=200), st.sampled_from(["", "- 1\n- 2\n", "sampling: 5\n", "base: nope\n",
                                                                "network: {num_heads: 0}\n", ":\n  - {\n"])))
def test_preset_yaml_text(tmp_path_factory, monkeypatch, capsys, text):
    from riga.pipeline import Registrator

    d = tmp_path_factory.mktemp("preset")
    (d / "p.yaml").write_text(text)
    np.save(d / "c.npy", POINTS)
    monkeypatch.setattr(Registrator, "prepare", lambda *a, **k: (_ for _ in ()).throw(_Started()))
    code, err = _run_cli(["register", str(d / "c.npy"), str(d / "c.npy"), "--preset", str(d / "p.yaml"),
                          "--weights", "none"], monkeypatch, capsys)
    assert code in (None, 2), (code, err)
    if code == 2:
        assert len([ln for ln in err.splitlines() if ln.startswith("riga: error:")]) == 1, err

