"""Many pairs: pair lists (:mod:`.pairs`), a crash-safe results store (:mod:`.store`),
executors on this machine or a Ray cluster (:mod:`.executors`) and ``riga batch`` (:mod:`.run`)."""

from riga.batch.executors import RegistrationSettings, make_executor, register_job
from riga.batch.pairs import PairJob, jobs_from_input
from riga.batch.store import ResultStore

__all__ = ["PairJob", "jobs_from_input", "ResultStore", "RegistrationSettings", "make_executor", "register_job"]
