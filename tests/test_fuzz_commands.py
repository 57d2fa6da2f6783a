"""Property-based fuzzing (hypothesis) of the commands' own inputs: pair lists, pairs.json and
gt.log, batch results stores, map options, evaluation logs, config files and every CLI option.

The property everywhere: a value is accepted (and then well-formed: finite numbers, no
self-pair, only finite 4x4 transforms trusted) or refused with riga's InputError / one line
and exit 2, never another exception. Cheap targets only (parsers and validators): the suite
runs ``RIGA_FUZZ_EXAMPLES`` examples per property (default 40); the recorded run used more
(docs/reliability.md). ``RIGA_FUZZ_JSON`` collects how many inputs each property saw.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import sqlite3
import tempfile
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from riga.errors import InputError, RigaError  # noqa: E402

EXAMPLES = int(os.environ.get("RIGA_FUZZ_EXAMPLES", "40"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck),
                derandomize=EXAMPLES <= 100, database=None)
COUNTS: dict[str, int] = {}
SCRATCH = Path(tempfile.mkdtemp(prefix="riga-fuzz-"))


def _count(name: str) -> None:
    COUNTS[name] = COUNTS.get(name, 0) + 1


@pytest.fixture(scope="module", autouse=True)
def _report():
    yield
    out = os.environ.get("RIGA_FUZZ_JSON")
    if out:
        with open(out, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(COUNTS) + "\n")


def _file(name: str, data: bytes | str) -> Path:
    p = SCRATCH / name
    if isinstance(data, str):
        p.write_text(data, encoding="utf-8", errors="surrogatepass")
    else:
        p.write_bytes(data)
    return p


# scan-like names, some of them the same file, some missing, some paths with odd parts
_word = st.one_of(st.sampled_from(["a.npy", "b.npy", "cloud_bin_3.ply", "cloud_bin_3.npy", "./a.npy", "../a.npy",
                                   "x/../a.npy", "/dev/null", "#", "a.npy#b", "\u00e9.ply", ".hidden.npy"]),
                  st.text(min_size=1, max_size=12).filter(lambda s: not s.isspace()))
_line = st.lists(_word, min_size=0, max_size=4).map(" ".join)


@FUZZ
@given(lines=st.lists(_line, max_size=8), raw=st.one_of(st.none(), st.binary(max_size=200)))
def test_pair_lists(lines, raw):
    from riga.batch.pairs import jobs_from_list

    _count("pair lists")
    (SCRATCH / "a.npy").write_bytes(b"")
    p = _file("pairs.txt", raw if raw is not None else "\n".join(lines))
    try:
        jobs = jobs_from_list(p)
    except InputError:
        return
    keys = [j.key for j in jobs]
    assert len(keys) == len(set(keys))
    for j in jobs:
        assert os.path.realpath(j.source) != os.path.realpath(j.target)
        assert j.i != j.j and 0 <= j.i < j.n and 0 <= j.j < j.n


_json = st.recursive(st.one_of(st.none(), st.booleans(), st.integers(), st.floats(), st.text(max_size=8)),
                     lambda kids: st.one_of(st.lists(kids, max_size=4),
                                            st.dictionaries(st.sampled_from(["pairs", "source", "target", "x"]), kids,
                                                            max_size=3)), max_leaves=20)


@FUZZ
@given(doc=st.one_of(_json, st.lists(st.fixed_dictionaries({"source": _word, "target": _word}), max_size=4)),
       wrap=st.booleans(), deep=st.integers(0, 3000))
def test_pairs_json(doc, wrap, deep):
    from riga.batch.pairs import jobs_from_pairs_json

    _count("pairs.json")
    text = json.dumps({"pairs": doc} if wrap else doc)
    if deep:
        text = "[" * deep + text + "]" * deep
    d = SCRATCH / "pj" / "inner"
    d.mkdir(parents=True, exist_ok=True)
    p = d / "pairs.json"
    p.write_text(text)
    try:
        jobs = jobs_from_pairs_json(p)
    except InputError:
        return
    assert all(os.path.realpath(j.source) != os.path.realpath(j.target) for j in jobs)


_num = st.one_of(st.integers(-3, 12).map(str), st.floats(allow_nan=True, allow_infinity=True).map(repr),
                 st.sampled_from(["", "x", "1e999", "-0", "0x1", "1,5", "٣"]))


@FUZZ
@given(records=st.lists(st.tuples(st.lists(_num, min_size=0, max_size=4), st.lists(st.lists(_num, min_size=3,
                                                                                               max_size=5),
                                                                                      min_size=3, max_size=5)),
                        max_size=4))
def test_gt_log_pair_sources(records):
    from riga.batch.pairs import jobs_from_gt_log

    _count("gt.log pair sources")
    text = "".join(" ".join(h) + "\n" + "".join(" ".join(r) + "\n" for r in rows) for h, rows in records)
    p = _file("gt.log", text)
    try:
        jobs = jobs_from_gt_log(p)
    except InputError:
        return
    assert jobs and all(j.i != j.j and 0 <= j.i < j.n and 0 <= j.j < j.n for j in jobs)


_cell = st.one_of(st.none(), st.integers(-(2**63), 2**63 - 1), st.floats(allow_nan=True), st.text(max_size=10),
                  st.binary(max_size=6))
_matrix_text = st.one_of(st.none(), st.text(max_size=20),
                         st.lists(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=5),
                                  max_size=5).map(json.dumps),
                         st.just(json.dumps(np.eye(4).tolist())))


@FUZZ
@given(schema=st.sampled_from(["v2", "v1", "foreign", "other", "garbage", "v2-wrong-meta"]),
       rows=st.lists(st.tuples(st.sampled_from(["ok", "failed"]), _matrix_text, _cell, _cell, _cell), max_size=5),
       settings_key=st.one_of(st.none(), st.text(max_size=4)))
def test_batch_stores(schema, rows, settings_key):
    from riga.batch import store as S
    from riga.batch.pairs import PairJob

    _count("batch stores")
    path = SCRATCH / "store.sqlite"
    path.unlink(missing_ok=True)
    if schema == "garbage":
        path.write_bytes(b"SQLite format 3\x00" + bytes(range(200)))
    else:
        db = sqlite3.connect(path)
        if schema in ("v2", "v2-wrong-meta"):
            db.execute(S._TABLE)
            db.execute(S._META)
            db.execute("INSERT INTO riga_meta VALUES ('schema', ?)", (S.SCHEMA if schema == "v2" else "riga-batch-9",))
        elif schema == "v1":
            db.execute(S._TABLE.replace(",\n    source_sha256 TEXT, target_sha256 TEXT, settings_sha256 TEXT", ""))
        elif schema == "foreign":
            db.execute("CREATE TABLE results (key TEXT, value TEXT)")
        else:
            db.execute("CREATE TABLE notes (x)")
        if schema in ("v2", "v1", "v2-wrong-meta"):
            width = len(S._COLUMNS_1) + (3 if schema != "v1" else 0)
            for k, (status, T, i, j, n) in enumerate(rows):
                vals = [f"s/{k}", "s", i, j, n, "a", "b", status, T] + [None] * (width - 9)
                with contextlib.suppress(sqlite3.Error):
                    db.execute(f"INSERT INTO results VALUES ({','.join('?' * width)})", vals)
        db.commit()
        db.close()
    try:
        store = S.ResultStore(path, settings_key)
    except InputError:
        assert schema in ("foreign", "other", "garbage", "v2-wrong-meta")
        return
    with store:
        results = store.results()
        for r in results:
            if r.status == "ok":
                assert r.transformation.shape == (4, 4) and np.isfinite(r.transformation).all()
        S.pending([PairJob("s", 0, 1, 2, "a", "b")], store)
        out = SCRATCH / "est"
        try:
            S.write_est_logs(results, out)
        except InputError:
            pass


@FUZZ
@given(spec=st.one_of(st.text(max_size=16), st.sampled_from(["auto", "all", "none", "window:3", "spatial:3"]),
                      st.tuples(st.sampled_from(["window", "spatial", "all", "x"]), _num).map(":".join)),
       n=st.integers(2, 40))
def test_map_loops(spec, n):
    from riga.mapping.edges import loop_pairs, parse_loops

    _count("map --loops")
    try:
        mode, value = parse_loops(spec, n)
    except InputError:
        return
    assert mode in ("all", "none", "window", "spatial") and math.isfinite(value) and value >= 0
    if mode != "spatial":
        assert all(0 <= i < j < n for i, j in loop_pairs(n, mode, value))


@FUZZ
@given(rows=st.lists(st.lists(_num, max_size=4).map(" ".join), max_size=6), n=st.integers(2, 5))
def test_map_sensors(rows, n):
    from riga.mapping.run import _sensors

    _count("map --sensors")
    p = _file("sensors.txt", "\n".join(rows))
    try:
        arr = _sensors(str(p), n)
    except InputError:
        return
    assert arr.shape == (n, 3) and np.isfinite(arr).all()


_entry = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-2, 2), st.sampled_from([0.0, 1.0, 1e308]))


@FUZZ
@given(mats=st.lists(st.lists(_entry, min_size=16, max_size=16), min_size=0, max_size=4),
       pairs=st.lists(st.tuples(st.integers(0, 4), st.integers(0, 4)), min_size=0, max_size=4),
       text=st.one_of(st.none(), st.text(max_size=80)))
def test_evaluate_logs(mats, pairs, text):
    from riga.data.logio import read_log
    from riga.evaluation.evaluate import PROTOCOLS, evaluate_scene
    from riga.data.logio import InfoRecord, LogRecord

    _count("evaluate logs")
    if text is None:
        body = "".join(f"{i} {j} 5\n" + "\n".join(" ".join(repr(v) for v in m[r * 4:r * 4 + 4]) for r in range(4))
                       + "\n" for (i, j), m in zip(pairs, mats))
    else:
        body = text
    p = _file("est.log", body)
    try:
        est = read_log(p)
    except InputError:
        return
    gt = [LogRecord(0, 2, 5, np.eye(4)), LogRecord(0, 3, 5, np.eye(4)), LogRecord(1, 4, 5, np.eye(4))]
    info = [InfoRecord(g.i, g.j, g.n, np.eye(6)) for g in gt]
    for proto in PROTOCOLS.values():
        try:
            res = evaluate_scene("s", gt, info, est, proto)
        except InputError:
            return
        assert 0.0 <= res.recall <= 1.0 and res.n_success <= res.n_estimated <= res.n


@FUZZ
@given(data=st.one_of(st.binary(max_size=300), st.text(max_size=300),
                      st.integers(0, 5000).map(lambda k: "a: " * 0 + "[" * k + "]" * k),
                      st.integers(1, 300).map(lambda k: "".join("  " * i + f"k{i}:\n" for i in range(k)))),
       kind=st.sampled_from(["yaml", "json"]))
def test_config_and_transform_files(data, kind):
    from riga.validate import MAX_DEPTH, _depth, structured_file

    _count("config / JSON files")
    p = _file(f"f.{kind}", data)
    try:
        obj = structured_file(p, "file", kind)
    except InputError:
        return
    assert _depth(obj) <= MAX_DEPTH


# ------------------------------------------------------------------------------ every CLI option
BASE = {"register": ["register", "a", "b"], "demo": ["demo"], "evaluate": ["evaluate", "--gt", "g", "--est", "e"],
        "benchmark": ["benchmark"], "batch": ["batch", "p", "--out", "o"], "map": ["map", "a", "b", "--out", "o"],
        "visualize": ["visualize", "a", "b", "--register", "--out", "o"]}


def _options():
    from riga.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = []
    for cmd in BASE:
        for a in sub.choices[cmd]._actions:
            if a.option_strings and not isinstance(a, (argparse._HelpAction, argparse._VersionAction)):
                out.append((cmd, a))
    return out


OPTIONS = _options()
_token = st.one_of(st.text(max_size=12), _num, st.sampled_from(["-1", "0", "1", "64", "65", "nan", "inf", "-inf",
                                                                "1e308", "4294967296", "--", "-", "none", "1x1",
                                                                "16x16", "spatial:nan"]))


def _parse(argv: list[str]) -> tuple[int | None, str, argparse.Namespace | None]:
    from riga.cli import build_parser

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            return None, "", build_parser(argv).parse_args(argv)
        except SystemExit as e:
            return e.code, err.getvalue(), None


@FUZZ
@given(k=st.integers(0, len(OPTIONS) - 1), values=st.lists(_token, min_size=0, max_size=3))
def test_every_cli_option(k, values):
    cmd, action = OPTIONS[k]
    _count("CLI options")
    argv = [*BASE[cmd], action.option_strings[-1], *values]
    code, err, ns = _parse(argv)
    if ns is None:
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1 and lines[0].startswith("riga: error: "), (argv, err)
        return
    value = getattr(ns, action.dest)
    for v in value if isinstance(value, (list, tuple)) else [value]:
        if isinstance(v, float):
            assert math.isfinite(v), (argv, v)


_vocab = st.one_of(_token, st.sampled_from(sorted({s for _, a in OPTIONS for s in a.option_strings}
                                                  | set(BASE) | {"train"}) ))


@FUZZ
@given(argv=st.lists(_vocab, max_size=8).filter(lambda a: not {"-h", "--help", "--version"} & set(a)))
def test_random_command_lines(argv):
    _count("random command lines")
    if "train" in argv[:1]:
        argv = argv[1:]  # riga train's parser imports torch: parsed in test_fuzz.py's YAML tests
    code, err, _ns = _parse(argv)
    if code is not None:
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1 and lines[0].startswith("riga: error: "), (argv, err)


def test_riga_errors_are_the_only_refusals():
    """The properties above accept InputError only: it is what every refusal here raises."""
    assert issubclass(InputError, RigaError)
