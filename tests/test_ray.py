"""--ray: the batch on Ray actors (a local 2-CPU instance) gives the local executor's est.log (the same pairs, poses to 1e-6)."""

from __future__ import annotations


import pytest

ray = pytest.importorskip("ray", reason="Ray is the optional riga[cluster] extra")

from _scans import scan_folder  # noqa: E402

from riga.cli import main  # noqa: E402


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    yield
    ray.shutdown()


def _same_log(a: str, b: str, atol: float = 1e-6) -> None:
    """Two est.log texts: the same pairs in the same order, poses equal to ``atol``. The last
    printed digit (1e-9) may differ between processes: ICP stops within its own tolerance, and
    summation order follows each process's thread count (seen once in 2026-12-17's runs)."""
    import numpy as np

    la, lb = a.splitlines(), b.splitlines()
    assert len(la) == len(lb)
    for x, y in zip(la, lb):
        if len(x.split()) == 3:  # "i j n" header of a pose
            assert x.split() == y.split()
        else:
            assert np.allclose(np.array(x.split(), float), np.array(y.split(), float), rtol=0, atol=atol), (x, y)


def test_ray_matches_two_local_workers(local_ray, tmp_path_factory):
    base = tmp_path_factory.mktemp("ray")
    scans = scan_folder(base, 3)
    local, on_ray, by_object = base / "local", base / "ray", base / "object"
    assert main(["batch", str(scans), "--out", str(local), "--workers", "2", "--quiet"]) == 0
    assert main(["batch", str(scans), "--out", str(on_ray), "--ray", "--quiet"]) == 0
    assert ray.is_initialized()  # joined the fixture's instance and left it running
    assert main(["batch", str(scans), "--out", str(by_object), "--ray", "--ray-send", "object", "--quiet"]) == 0
    est = (local / scans.name / "est.log").read_text()
    assert est.count("\n") == 3 * 5  # 3 pairs of 3 scans
    for other in (on_ray, by_object):
        _same_log(est, (other / scans.name / "est.log").read_text())
    from riga.batch.store import ResultStore

    with ResultStore(on_ray / "results.sqlite") as st:
        assert len({r.worker for r in st.results()}) == 2  # two actors
