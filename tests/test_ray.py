"""--ray: the batch on Ray actors (a local 2-CPU instance) gives the local executor's est.log (the same pairs, poses to 1e-6)."""

from __future__ import annotations


import pytest

ray = pytest.importorskip("ray", reason="Ray is the optional riga[cluster] extra")

pytestmark = pytest.mark.slow  # starting a local Ray instance alone takes ~15 s

from _scans import assert_same_est_log, scan_folder  # noqa: E402

from riga.cli import main  # noqa: E402


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    yield
    ray.shutdown()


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
        assert_same_est_log(est, (other / scans.name / "est.log").read_text())
    from riga.batch.store import ResultStore

    with ResultStore(on_ray / "results.sqlite") as st:
        assert len({r.worker for r in st.results()}) == 2  # two actors
