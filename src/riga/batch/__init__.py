"""Many pairs: pair lists (:mod:`.pairs`), a crash-safe results store (:mod:`.store`),
executors on this machine or a Ray cluster (:mod:`.executors`) and ``riga batch`` (:mod:`.run`).

The names below load on first use (PEP 562), so the parser's :mod:`.options` imports no torch."""

from riga.lazy import lazy_names

_LAZY = {"RegistrationSettings": "riga.batch.executors", "make_executor": "riga.batch.executors",
         "register_job": "riga.batch.executors", "PairJob": "riga.batch.pairs", "jobs_from_input": "riga.batch.pairs",
         "ResultStore": "riga.batch.store"}

__all__ = ["PairJob", "jobs_from_input", "ResultStore", "RegistrationSettings", "make_executor", "register_job"]


__getattr__, __dir__ = lazy_names(__name__, _LAZY, globals())
