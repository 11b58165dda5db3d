"""Fixtures the controller tests share."""

import fcntl
import os
import pickle

import pytest

from quadcosim.controller.fuzzy import FuzzyConfig, build_control_system
from quadcosim.controller.fuzzy_table import cache_path


@pytest.fixture(scope="session")
def system(tmp_path_factory):
    """scikit-fuzzy's Mamdani system of the default FuzzyConfig: the independent reference the
    fuzzy table and the fuzzy system are held to.

    Built once per test run: scikit-fuzzy takes seconds of CPU (it composes its rule graph anew
    for every rule added), and test_fuzzy_table.py and test_fuzzy_system.py may run on different
    xdist workers. The first worker to ask builds it and leaves it pickled in the run's shared
    temporary folder; the others, waiting on the lock, load that (milliseconds): the same
    scikit-fuzzy object, rules, sets and graph, evaluated by scikit-fuzzy as built."""
    if "PYTEST_XDIST_WORKER" not in os.environ:  # one process runs every test
        return build_control_system(FuzzyConfig())
    run_folder = tmp_path_factory.getbasetemp().parent  # the workers' common folder
    shared = cache_path(FuzzyConfig(), run_folder).with_suffix(".skfuzzy.pickle")
    with open(f"{shared}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if shared.is_file():
            return pickle.loads(shared.read_bytes())
        built = build_control_system(FuzzyConfig())
        partial = shared.with_suffix(".partial")
        partial.write_bytes(pickle.dumps(built))
        partial.replace(shared)  # whole or absent, should this worker die writing it
        return built
