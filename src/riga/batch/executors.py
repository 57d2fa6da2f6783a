"""Executors: the same pair jobs on this process, on N local processes, or on Ray actors.

Every worker (process or Ray actor) holds one loaded :class:`riga.Registrator` (or the
FPFH baseline) and runs :func:`register_job` on each job it gets; a result depends only
on the job and the :class:`RegistrationSettings` (RIGA seeds FPS, support subsets and
RANSAC from the settings' seed, workers run one torch thread), so it is the same
whichever worker or executor computed it. Scheduling is the engines' own:
:class:`concurrent.futures.ProcessPoolExecutor` here, :class:`ray.util.ActorPool` there.
"""

from __future__ import annotations

import os
import socket
import time
import warnings
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass
from typing import Callable, Iterator

import numpy as np

from riga.batch.options import METHODS
from riga.batch.pairs import PairJob
from riga.batch.store import PairResult
from riga.errors import RigaError

RAY_CONNECT_TIMEOUT = 15.0  # seconds a cluster has to answer --ray ADDRESS


@dataclass(frozen=True)
class RegistrationSettings:
    """How each pair is registered. ``method``: ``riga`` (a Registrator of ``preset`` /
    ``weights``) or ``fpfh`` (Open3D FPFH + RANSAC, then the same point-to-plane ICP).
    ``information``: also compute the (6, 6) information matrix of each result (for the
    pose graph) from the clouds voxelised at ``voxel_size`` (or 2.5 cm)."""

    method: str = "riga"
    preset: str = "indoor"
    weights: str | None = "default"
    voxel_size: float | None = None
    seed: int = 0
    estimator: str | None = None
    icp: bool | None = None
    information: bool = False
    threads: int = 1

    def to_dict(self) -> dict:
        return asdict(self)


class _Worker:
    """What one worker holds: the settings and one loaded model."""

    def __init__(self, settings: RegistrationSettings) -> None:
        import torch

        if settings.method not in METHODS:
            raise RigaError(f"unknown method {settings.method!r}; choose {' or '.join(METHODS)}")
        torch.set_num_threads(max(1, int(settings.threads)))
        self.settings = settings
        self.name = f"{socket.gethostname()}:{os.getpid()}"
        self.registrator = None
        if settings.method == "riga":
            from riga import Registrator

            # The preset or YAML goes in as named, so "default" weights resolve as for `riga
            # register` (a YAML's weights: key or its base preset's file); the voxel overrides.
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self.registrator = Registrator(settings.preset, weights=settings.weights, seed=settings.seed,
                                               voxel_size=settings.voxel_size)

    def run(self, job: PairJob, source=None, target=None) -> PairResult:
        return register_job(self, job, source, target)


def _voxel(settings: RegistrationSettings, registrator) -> float:
    if settings.voxel_size:
        return float(settings.voxel_size)
    if registrator is not None and registrator.config.sampling.voxel_size:
        return float(registrator.config.sampling.voxel_size)
    return 0.025


def register_job(worker: _Worker, job: PairJob, source=None, target=None) -> PairResult:
    """Register one job; a bad input or a failure becomes a ``failed`` result with the reason.

    ``source`` / ``target``: already loaded PointClouds (sent through Ray's object store),
    else the job's paths are read here.
    """
    from riga import load_cloud

    t0 = time.perf_counter()
    s = worker.settings
    try:
        src = source if source is not None else load_cloud(job.source, name="source")
        tgt = target if target is not None else load_cloud(job.target, name="target")
        if job.source_sensor is not None:
            src = src.with_sensor(job.source_sensor)
        if job.target_sensor is not None:
            tgt = tgt.with_sensor(job.target_sensor)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if s.method == "riga":
                r = worker.registrator.register(src, tgt, estimator=s.estimator, icp=s.icp)
                T, ok, fit, ninl, ir = r.transformation, r.success, r.fitness, r.num_inliers, r.inlier_ratio
            else:
                T, ok, fit, ninl, ir = _fpfh(src, tgt, _voxel(s, None), s.seed)
        out = PairResult(job, "ok", np.asarray(T, dtype=np.float64), bool(ok), float(fit), int(ninl),
                         float(ir), None, 0.0, worker.name)
        if s.information:
            out.information = information_matrix(src.points, tgt.points, out.transformation,
                                                  _voxel(s, worker.registrator))
    except RigaError as e:
        out = PairResult(job, "failed", error=str(e), worker=worker.name)
    except Exception as e:  # noqa: BLE001 - a batch records any failure of one pair and goes on
        out = PairResult(job, "failed", error=f"{type(e).__name__}: {e}", worker=worker.name)
    out.seconds = time.perf_counter() - t0
    return out


def _fpfh(src, tgt, voxel: float, seed: int):
    """Open3D FPFH + RANSAC, refined by point-to-plane ICP; success by Open3D's
    reconstruction-system rule (information[5, 5] / min(#points) >= 0.3)."""
    from riga.evaluation.baselines import fpfh_ransac, icp_point_to_plane

    g = fpfh_ransac(src, tgt, voxel_size=voxel, seed=seed)
    r = icp_point_to_plane(src, tgt, voxel_size=voxel, threshold=1.5 * voxel, init=g.transformation)
    T = r.transformation
    sp, tp = g.prepared[0].points, g.prepared[1].points
    info = information_matrix(sp, tp, T, voxel, downsample=False)
    overlap = info[5, 5] / max(1, min(len(sp), len(tp)))
    n_in = int(round(info[5, 5]))
    return T, overlap >= 0.3, float(r.fitness), n_in, float(overlap)


def information_matrix(source: np.ndarray, target: np.ndarray, T: np.ndarray, voxel: float,
                       downsample: bool = True) -> np.ndarray:
    """(6, 6) information of the alignment ``T`` of source (N, 3) into target (M, 3): Open3D's
    ``get_information_matrix_from_point_clouds`` at 1.5·voxel on the clouds voxelised at ``voxel``."""
    import open3d as o3d

    def pc(p):
        c = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(p, dtype=np.float64)))
        return c.voxel_down_sample(voxel) if downsample else c

    return np.asarray(o3d.pipelines.registration.get_information_matrix_from_point_clouds(
        pc(source), pc(target), 1.5 * voxel, np.asarray(T, dtype=np.float64)))


# ---------------------------------------------------------------------------- executors
_PROCESS_WORKER: _Worker | None = None


def _init_process(settings: RegistrationSettings) -> None:
    import signal

    global _PROCESS_WORKER
    # Ctrl-C and a closed terminal reach the whole process group: the driver decides (it stops
    # after the pairs in hand, riga.interrupts), so a worker neither dies nor prints a traceback
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    _PROCESS_WORKER = _Worker(settings)


def _run_in_process(job: PairJob) -> PairResult:
    return _PROCESS_WORKER.run(job)  # type: ignore[union-attr]


class LocalExecutor:
    """``workers`` = 1: this process; more: that many spawned processes, each with one model."""

    name = "local"

    def __init__(self, settings: RegistrationSettings, workers: int = 1) -> None:
        if workers < 1:
            raise RigaError(f"--workers must be >= 1, got {workers}")
        self.settings, self.workers = settings, int(workers)
        self._pool: ProcessPoolExecutor | None = None
        self._worker: _Worker | None = None

    def map(self, jobs: list[PairJob]) -> Iterator[PairResult]:
        """Results as they finish (any order)."""
        if self.workers == 1:
            import torch

            threads = torch.get_num_threads()  # the worker sets its own; give the caller's back
            try:
                if self._worker is None:
                    self._worker = _Worker(self.settings)
                torch.set_num_threads(max(1, int(self.settings.threads)))
                for job in jobs:
                    yield self._worker.run(job)
            finally:
                torch.set_num_threads(threads)
            return
        import multiprocessing as mp

        if self._pool is None:
            self._pool = ProcessPoolExecutor(self.workers, mp_context=mp.get_context("spawn"),
                                             initializer=_init_process, initargs=(self.settings,))
        todo = iter(jobs)
        running = set()
        for job in todo:  # keep two jobs per worker in flight so none waits on the driver
            running.add(self._pool.submit(_run_in_process, job))
            if len(running) >= 2 * self.workers:
                break
        while running:
            done, running = wait(running, return_when=FIRST_COMPLETED)
            for f in done:
                yield f.result()
                nxt = next(todo, None)
                if nxt is not None:
                    running.add(self._pool.submit(_run_in_process, nxt))

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class RayExecutor:
    """Ray actors, each holding one model. ``address``: None starts a local Ray instance
    (``num_cpus`` CPUs), ``auto`` joins the running cluster, else ``ray://host:port`` or
    ``host:port``. ``send``: ``path`` (workers read the scans from shared storage) or
    ``object`` (the driver reads them once and ships them through Ray's object store)."""

    name = "ray"

    def __init__(self, settings: RegistrationSettings, address: str | None = None, workers: int | None = None,
                 num_cpus: int | None = None, send: str = "path") -> None:
        try:
            import ray
        except ImportError as e:
            raise RigaError("--ray needs Ray: pip install 'riga[cluster]'") from e
        if send not in ("path", "object"):
            raise RigaError(f"unknown --ray-send {send!r}; choose path or object")
        self.ray, self.settings, self.send = ray, settings, send
        self._started = False
        if not ray.is_initialized():
            if address is None:
                ray.init(num_cpus=num_cpus or workers or 2, include_dashboard=False, log_to_driver=False,
                         configure_logging=False)
            else:
                probe_ray_address(address)
                with _deadline(RAY_CONNECT_TIMEOUT, f"--ray {address}: the cluster did not answer within "
                                                    f"{RAY_CONNECT_TIMEOUT:g} s"):
                    try:
                        ray.init(address=address, log_to_driver=False, configure_logging=False)
                    except (ConnectionError, RuntimeError, ValueError) as exc:  # no cluster, a wrong address
                        raise RigaError(f"--ray {address}: {' '.join(str(exc).split())[:300]}") from None
            self._started = True
        n = workers or max(1, int(ray.cluster_resources().get("CPU", 1)) // max(1, settings.threads))
        actor = ray.remote(num_cpus=settings.threads)(_Worker)
        self._actors = [actor.remote(settings) for _ in range(n)]
        self.workers = n

    def map(self, jobs: list[PairJob]) -> Iterator[PairResult]:
        from ray.util import ActorPool

        ray = self.ray
        if self.send == "object":
            from riga import load_cloud

            def refs(job):
                out = []
                for p, side in ((job.source, "source"), (job.target, "target")):
                    try:
                        out.append(ray.put(load_cloud(p, name=side)))
                    except RigaError:
                        out.append(None)  # the worker reads the path and records the reason
                return out

            submit: Callable = lambda a, job: a.run.remote(job, *refs(job))  # noqa: E731
        else:
            submit = lambda a, job: a.run.remote(job)  # noqa: E731
        yield from ActorPool(self._actors).map_unordered(submit, jobs)

    def close(self) -> None:
        for a in self._actors:
            self.ray.kill(a)
        self._actors = []
        if self._started:
            self.ray.shutdown()


def probe_ray_address(address: str, timeout: float = 5.0) -> None:
    """Refuse a ``host:port`` (or ``ray://host:port``) where nothing listens, at once: Ray itself
    retries an unreachable address for minutes. ``auto`` is left to Ray (it fails fast)."""
    if address == "auto":
        return
    hostport = address.split("://", 1)[-1].rstrip("/")
    host, sep, port = hostport.rpartition(":")
    if not sep or not port.isdigit() or not 0 < int(port) < 65536 or not host:
        raise RigaError(f"--ray {address!r}: give auto, host:port or ray://host:port")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as exc:
        raise RigaError(f"--ray {address}: no Ray cluster answers there "
                        f"({exc.strerror or type(exc).__name__})") from None


class _deadline:
    """Within the block, a watchdog ends the process (exit 2, one line) after ``seconds``: for
    library calls that retry without a bound of their own (ray.init on a silent cluster)."""

    def __init__(self, seconds: float, message: str) -> None:
        self.seconds, self.message = seconds, message
        self._timer = None

    def _expire(self) -> None:
        from riga import atomic

        atomic.discard_all()
        os.write(2, f"riga: error: {self.message}\n".encode())
        os._exit(2)

    def __enter__(self):
        import threading

        self._timer = threading.Timer(self.seconds, self._expire)
        self._timer.daemon = True
        self._timer.start()
        return self

    def __exit__(self, *exc) -> None:
        self._timer.cancel()


def make_executor(settings: RegistrationSettings, workers: int = 1, ray: str | None = None,
                  use_ray: bool = False, ray_send: str = "path"):
    """A :class:`LocalExecutor`, or a :class:`RayExecutor` when ``use_ray`` (``ray``: its address)."""
    if use_ray:
        return RayExecutor(settings, ray, workers=workers if workers > 1 else None, send=ray_send)
    return LocalExecutor(settings, workers)
