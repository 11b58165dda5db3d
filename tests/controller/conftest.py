"""Fixtures the controller tests share."""

import fcntl
import os
import pickle

import numpy as np
import pytest

from quadcosim.controller.fuzzy import (
    FuzzyConfig,
    FuzzyGains,
    build_control_system,
    evaluate_reference,
)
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


@pytest.fixture(scope="session")
def reference_at_sets():
    """f(system, {name: (e_n, edot_n)}) -> {name: scikit-fuzzy's FuzzyGains there}, in one
    compute: one costs ~0.1 s CPU whatever the points (scikit-fuzzy derives its rule order again
    each time) and evaluates an array point by point, so each set's values are bit for bit those
    of a call of its own (checked when this was written)."""

    def reference(system, sets):
        gains = evaluate_reference(
            system,
            np.concatenate([e_n for e_n, _ in sets.values()]),
            np.concatenate([edot_n for _, edot_n in sets.values()]),
        )
        by_name, start = {}, 0
        for name, (e_n, _) in sets.items():
            stop = start + len(e_n)
            by_name[name] = FuzzyGains(*(values[start:stop] for values in gains))
            start = stop
        return by_name

    return reference
