"""``riga benchmark``: its flags (:mod:`riga.evaluation.options`, every number bounded), turned
into :class:`~riga.evaluation.suites.BenchmarkOptions` for :func:`~riga.evaluation.suites.run_suite`.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import fields

from riga.evaluation.options import _samples_arg, add_benchmark_arguments  # noqa: F401 (re-exported)
from riga.evaluation.suites import BenchmarkOptions, run_suite
from riga.evaluation.tables import jsonable


# --------------------------------------------------------------------------- CLI glue


def run_benchmark(args: argparse.Namespace) -> int:
    """``riga benchmark``: the flags as :class:`BenchmarkOptions`, one :func:`run_suite`, its Markdown printed."""
    from riga import validate
    from riga.atomic import make_dirs
    from riga.model.weights import parse_weights

    validate.output_dir(args.out, "--out")  # before any pair is registered
    if args.preset is not None:
        validate.preset(args.preset)
    make_dirs(args.out)
    names = {f.name for f in fields(BenchmarkOptions)}
    opts = BenchmarkOptions(**{k: v for k, v in vars(args).items() if k in names})
    opts.weights = parse_weights(opts.weights)
    opts.samples = [n for n in opts.samples if n is not None]  # '--samples none': no sweep
    text, payload = run_suite(opts)
    sys.stdout.write(text)
    if opts.json:
        sys.stdout.write(json.dumps(jsonable(payload), indent=2, allow_nan=False) + "\n")
    sys.stdout.flush()
    return 0
