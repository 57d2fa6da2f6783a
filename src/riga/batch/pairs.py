"""Which pairs a batch registers: a folder of scans, a ``source target`` list, a 3DMatch
``gt.log`` or the shared ``pairs.json``.

Each pair becomes a :class:`PairJob` named by its scene and 3DMatch fragment ids
(``cloud_bin_N.*`` keeps ``N``; other names get their index in the sorted folder), so
results can be written as a per-scene ``est.log``: record ``i j n`` with the matrix
that maps fragment ``j`` (the source) into fragment ``i`` (the target).
"""

from __future__ import annotations

import hashlib
import os
import re
from dataclasses import asdict, dataclass
from pathlib import Path

from riga.errors import InputError

_BIN = re.compile(r"cloud_bin_(\d+)$")


@dataclass(frozen=True)
class PairJob:
    """One registration: ``source`` (fragment ``j``) into ``target`` (fragment ``i``) of ``scene``
    with ``n`` fragments. ``key`` names it uniquely in the results store.
    ``source_sensor`` / ``target_sensor``: (3,) sensor positions in each scan's frame
    when it is not the frame's origin (moved scans)."""

    scene: str
    i: int
    j: int
    n: int
    source: str
    target: str
    source_sensor: tuple[float, float, float] | None = None
    target_sensor: tuple[float, float, float] | None = None
    source_digest: str | None = None  # SHA-256 of the files' bytes (file_digest), for resume
    target_digest: str | None = None

    @property
    def key(self) -> str:
        return f"{self.scene}/{self.i}_{self.j}"

    def to_dict(self) -> dict:
        return asdict(self)


def file_digest(path: str | Path) -> str | None:
    """SHA-256 of a file's bytes (None when it cannot be read: the pair is then recorded failed)."""
    h = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            while chunk := fh.read(1 << 20):
                h.update(chunk)
    except OSError:
        return None
    return h.hexdigest()


def with_digests(jobs: list[PairJob]) -> list[PairJob]:
    """The jobs with the content digests of their two files (each file read once)."""
    from dataclasses import replace

    cache: dict[str, str | None] = {}

    def digest(p: str) -> str | None:
        if p not in cache:
            cache[p] = file_digest(p)
        return cache[p]

    return [replace(j, source_digest=digest(j.source), target_digest=digest(j.target)) for j in jobs]


def _extensions() -> tuple[str, ...]:
    from riga.geometry.io import SUPPORTED_EXTENSIONS

    return tuple(SUPPORTED_EXTENSIONS)


def fragment_id(path: str | Path) -> int | None:
    """``N`` of ``cloud_bin_N.<ext>``, else None."""
    m = _BIN.match(Path(path).name.split(".")[0])
    return int(m.group(1)) if m else None


def scan_files(folder: str | Path) -> list[Path]:
    """Scans in ``folder`` (readable extensions), by fragment id where named like 3DMatch, else by name.

    Missing or unreadable files are the executor's business: a folder lists what is there.
    """
    folder = Path(folder)
    exts = _extensions()
    files = [p for p in folder.iterdir()
             if p.is_file() and p.suffix.lower() in exts and not p.name.startswith(".")]

    def order(p: Path):
        k = fragment_id(p)
        return (0, k, p.name) if k is not None else (1, 0, p.name)

    return sorted(files, key=order)


def _ids(files: list[Path]) -> list[int]:
    ids = [fragment_id(p) for p in files]
    if all(k is not None for k in ids) and len(set(ids)) == len(ids):
        return ids  # type: ignore[return-value]
    return list(range(len(files)))


def jobs_from_folder(folder: str | Path, mode: str = "all", scene: str | None = None) -> list[PairJob]:
    """Pairs among the scans of ``folder``: ``all`` (every i < j) or ``sequence`` (neighbours)."""
    folder = Path(folder)
    files = scan_files(folder)
    if len(files) < 2:
        raise InputError(f"{folder}: fewer than two scans ({len(files)}) with a readable extension")
    ids = _ids(files)
    n = max(ids) + 1
    scene = scene or folder.resolve().name
    idx = range(len(files))
    if mode == "all":
        pairs = [(a, b) for a in idx for b in idx if a < b]
    elif mode == "sequence":
        pairs = [(a, a + 1) for a in idx[:-1]]
    else:
        raise InputError(f"unknown pair mode {mode!r}; choose all or sequence")
    return [PairJob(scene, ids[a], ids[b], n, str(files[b]), str(files[a])) for a, b in pairs]


def _find_scan(folder: Path, k: int) -> str:
    for ext in _extensions():
        p = folder / f"cloud_bin_{k}{ext}"
        if p.is_file():
            return str(p)
    return str(folder / f"cloud_bin_{k}.ply")  # missing: recorded as failed when it is read


def jobs_from_gt_log(path: str | Path, scans: str | Path | None = None) -> list[PairJob]:
    """The pairs of a 3DMatch ``gt.log``; fragments ``cloud_bin_N.*`` from ``scans``
    (default: the gt.log's folder). Record ``i j n`` registers ``j`` into ``i``."""
    from riga.data.logio import read_log

    path = Path(path)
    folder = Path(scans) if scans else path.parent
    scene = path.parent.name
    records = read_log(path)
    for r in records:
        if r.i == r.j:
            raise InputError(f"{path}: record {r.i} {r.j} {r.n} pairs fragment {r.i} with itself")
        if not (0 <= r.i < r.n and 0 <= r.j < r.n):
            raise InputError(f"{path}: record {r.i} {r.j} {r.n} names a fragment outside 0..{r.n - 1}")
    if not records:
        raise InputError(f"{path}: no pairs")
    return [PairJob(scene, r.i, r.j, r.n, _find_scan(folder, r.j), _find_scan(folder, r.i)) for r in records]


def jobs_from_list(path: str | Path) -> list[PairJob]:
    """``source target`` per line (``#`` comments; paths relative to the list's folder).
    The scene is the source's folder name; fragment ids from ``cloud_bin_N`` names, else
    each distinct path gets the next id in order of appearance."""
    path = Path(path)
    try:
        raw = path.read_bytes()
        text = raw.decode("utf-8")
    except OSError as exc:
        raise InputError(f"pair list {path}: cannot read it ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"pair list {path} is not UTF-8 text (byte {exc.start}); give 'source target' lines, "
                         "a gt.log or a pairs.json") from None
    rows = []
    for ln, line in enumerate(text.lstrip("\ufeff").splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        if len(parts) != 2:
            raise InputError(f"{path}:{ln}: expected 'source target', got {line!r}")
        if "\x00" in line:
            raise InputError(f"{path}:{ln}: a NUL byte in a file name")
        row = tuple(os.path.abspath(path.parent / p) for p in parts)
        if _same_file(*row):
            raise InputError(f"{path}:{ln}: {parts[0]} is paired with itself")
        rows.append(row)
    return _jobs_from_path_pairs(rows, path)


def _same_file(a: str, b: str) -> bool:
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def jobs_from_pairs_json(path: str | Path) -> list[PairJob]:
    """The shared ``3dmatch/pairs.json`` (``source``/``target`` relative to its data root);
    pairs listed twice (3DMatch and 3DLoMatch) are registered once."""
    from riga.validate import structured_file

    path = Path(path)
    doc = structured_file(path, "pairs file", "json")
    try:
        entries = doc["pairs"] if isinstance(doc, dict) else doc
        base = path.parent.parent
        rows = []
        for e in entries:
            if not (isinstance(e["source"], str) and isinstance(e["target"], str)) or \
                    "\x00" in e["source"] + e["target"]:
                raise TypeError(f"source and target must be paths, got {e['source']!r}, {e['target']!r}")
            rows.append((os.path.abspath(base / e["source"]), os.path.abspath(base / e["target"])))
    except (ValueError, KeyError, TypeError, IndexError) as exc:
        raise InputError(f"{path}: not a pairs file ({type(exc).__name__}: {exc})") from None
    for s, t in rows:
        if _same_file(s, t):
            raise InputError(f"{path}: {s} is paired with itself")
    return _jobs_from_path_pairs(rows, path)


def _jobs_from_path_pairs(rows: list[tuple[str, str]], where: Path) -> list[PairJob]:
    """One job per distinct pair; a pair's scene is its source's folder name, and the scans of each
    scene are numbered by their ``cloud_bin_N`` ids when those are distinct, else in order of
    appearance, so the ids of a scene's est.log never collide."""
    if not rows:
        raise InputError(f"{where}: no pairs")
    by_scene: dict[str, list[tuple[str, str]]] = {}
    for s, t in rows:
        by_scene.setdefault(Path(s).parent.name, []).append((s, t))
    out: list[PairJob] = []
    for scene, pairs in by_scene.items():
        paths = list(dict.fromkeys(p for s, t in pairs for p in (t, s)))
        ids = {p: fragment_id(p) for p in paths}
        if any(k is None for k in ids.values()) or len(set(ids.values())) != len(paths):
            ids = {p: k for k, p in enumerate(paths)}  # not all 3DMatch-named: in order of appearance
        n = max(ids.values()) + 1  # type: ignore[type-var]
        seen: set[str] = set()
        for s, t in pairs:
            job = PairJob(scene, ids[t], ids[s], n, s, t)  # type: ignore[arg-type]
            if job.key not in seen:
                seen.add(job.key)
                out.append(job)
    return out


def jobs_from_input(spec: str | Path, mode: str = "all", scans: str | Path | None = None) -> list[PairJob]:
    """Jobs from a folder, a ``.log`` (3DMatch gt.log), a ``.json`` pairs file or a text list."""
    p = Path(spec)
    if p.is_dir():
        return jobs_from_folder(p, mode)
    if not p.is_file():
        raise InputError(f"pairs: no such folder or file: {p}")
    if p.suffix == ".log":
        return jobs_from_gt_log(p, scans)
    if p.suffix == ".json":
        return jobs_from_pairs_json(p)
    return jobs_from_list(p)
