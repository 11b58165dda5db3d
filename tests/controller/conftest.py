"""Fixtures the controller tests share."""

import fcntl
import pickle

import pytest

from quadcosim.controller.fuzzy import FuzzyConfig, build_control_system


@pytest.fixture(scope="session")
def system(tmp_path_factory, worker_id):
    """scikit-fuzzy's Mamdani system of the default FuzzyConfig: the independent reference the
    fuzzy table and the fuzzy system are held to.

    Built once per test run: scikit-fuzzy takes seconds of CPU (it composes its rule graph anew
    for every rule added), and test_fuzzy_table.py and test_fuzzy_system.py may run on different
    xdist workers. The first worker to ask builds it and leaves it pickled in the run's shared
    temporary folder; the others, waiting on the lock, load that (milliseconds): the same
    scikit-fuzzy object, rules, sets and graph, evaluated by scikit-fuzzy as built."""
    if worker_id == "master":  # not under xdist
        return build_control_system(FuzzyConfig())
    shared = tmp_path_factory.getbasetemp().parent / "fuzzy_control_system.pickle"
    with open(f"{shared}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if shared.is_file():
            return pickle.loads(shared.read_bytes())
        built = build_control_system(FuzzyConfig())
        shared.write_bytes(pickle.dumps(built))
        return built
