"""``riga train``: its arguments, the run, and a clean stop on SIGTERM.

Nothing heavy is imported until the command runs, so ``riga --help`` and argument errors
do not wait for PyTorch.
"""

from __future__ import annotations

import threading


def add_train_arguments(parser) -> None:
    """Arguments of ``riga train``."""
    parser.add_argument("--config", required=True, metavar="FILE",
                        help="training YAML: RigaConfig sections (optionally 'base: <preset>'), "
                             "'data:' and 'run:' sections (see configs/train-indoor.yaml)")
    parser.add_argument("--resume", nargs="?", const=True, default=None, metavar="CHECKPOINT",
                        help="continue from the newest checkpoint in the output folder, or from CHECKPOINT")
    parser.add_argument("--out", metavar="DIR", default=None, help="output folder (overrides run.out_dir)")
    parser.add_argument("--max-steps", type=int, default=None, metavar="N",
                        help="stop after N optimizer steps in total (overrides run.max_steps)")
    parser.add_argument("--max-minutes", type=float, default=None, metavar="M",
                        help="stop after M minutes of training (overrides run.max_minutes); weights are written")
    parser.add_argument("--quiet", action="store_true", help="no progress bar or validation printout")
    parser.add_argument("--device", default=None, help="auto | cpu | cuda (overrides run.device)")
    parser.add_argument("--init-weights", default=None, metavar="FILE",
                        help="start from these safetensors weights instead of a random initialisation")


def run_train(args) -> int:
    """``riga train``: returns 0 when done, 130 after Ctrl-C or SIGTERM (a checkpoint is written)."""
    import signal

    from riga.training import datasets
    from riga.training.checks import check_setup
    from riga.training.config import load_train_config
    from riga.training.loop import STOP_REQUESTED, Trainer

    def _stop(signum, frame):  # background jobs ignore SIGINT: make `kill PID` stop cleanly
        # only note it: fit() raises KeyboardInterrupt after the step in hand. Raising here could
        # unwind the main thread while SciPy's KD-tree worker threads (pair preparation) still
        # read its arrays, which crashed `riga batch` the same way (riga.batch.run)
        STOP_REQUESTED["sigterm"] = True

    STOP_REQUESTED["sigterm"] = False
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _stop)
    setup = load_train_config(args.config)
    run = setup.run
    if getattr(args, "out", None):
        run.out_dir = str(args.out)
    if getattr(args, "max_steps", None) is not None:
        run.max_steps = args.max_steps
    if getattr(args, "max_minutes", None) is not None:
        run.max_minutes = args.max_minutes
    if getattr(args, "quiet", False):
        run.quiet = True
    if getattr(args, "device", None):
        run.device = args.device
    check_setup(setup, getattr(args, "resume", None))  # every refusal before any work
    train_set, val_set = datasets.build_datasets(setup.data)
    trainer = Trainer(setup.config, train_set, val_set, run=run, data=setup.data,
                      init_weights=getattr(args, "init_weights", None))
    try:
        resume = getattr(args, "resume", None)
        if resume:
            d = trainer.resume(None if resume is True else resume)
            if not run.quiet and trainer.dist.main:
                print(f"resuming from {d} (step {trainer.step}, epoch {trainer.epoch})")
        try:
            trainer.fit()
        except KeyboardInterrupt:
            return 130
        path = trainer.export_weights()
        if path is not None and not run.quiet:
            print(f"weights written to {path}")
        return 0
    finally:
        trainer.close()
