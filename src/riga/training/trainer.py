"""The trainer's historical import path: ``from riga.training.trainer import Trainer`` keeps
working. The code lives in :mod:`riga.training.loop` (the training loop),
:mod:`riga.training.checkpoint` (checkpoints on disk), :mod:`riga.training.prepared`
(prepared pairs), :mod:`riga.training.train_log`, :mod:`riga.training.validation` and
:mod:`riga.training.command` (``riga train``)."""

from riga.training.command import add_train_arguments, run_train
from riga.training.loop import FINE_LEVEL_PARTS, STOP_REQUESTED, Trainer
from riga.training.prepared import PreparedPair
from riga.training.train_log import LOG_FIELDS

__all__ = ["FINE_LEVEL_PARTS", "LOG_FIELDS", "STOP_REQUESTED", "PreparedPair", "Trainer",
           "add_train_arguments", "run_train"]
