"""The pin's tolerances: how far floating point alone moves the pinned table on this machine.

    python tools/pin_tolerance.py         fly the compare table plainly and under each variant
                                          (a subprocess each, this checkout's sources) and write
                                          each metric's spread and tolerance into the pin
                                          (docs/results/compare.json, "tolerance"); the pinned
                                          flights are left as they are

A flight is bit-identical run to run on one machine, not across CPUs: numpy and OpenBLAS choose
their kernels by the CPU, glibc's libm picks FMA versions of sin, cos, exp, log and pow, and
another compiler may contract a*b + c into one FMA in the plant. Each variant makes this machine
choose otherwise (VARIANTS, x86-64 Linux's names; "all" sets them together):

    numpy-baseline      NPY_DISABLE_CPU_FEATURES = the dispatched SIMD targets this CPU has
    openblas-*          OPENBLAS_CORETYPE = Sandybridge (AVX, no FMA), Prescott (SSE3)
    libm-without-fma    GLIBC_TUNABLES = glibc.cpu.hwcaps=-AVX2,-FMA (glibc's plain libm)
    fmu-fma             QUADCOSIM_FMU_CFLAGS = -march=native -ffp-contract=fast (the plant with
                        FMA; the default -std=c99 build contracts nothing, -ffp-contract=off is
                        that build bit for bit)

OSQP is compiled into its wheel without CPU dispatch and is not rebuilt here: it sees the
variants only through its inputs. A variant whose setting did not take (its `fingerprint`:
numpy's SIMD targets, OpenBLAS's core, libm's results, the FMU's build, equals the plain one) is
an error, not a zero spread.

A continuous metric's spread is the largest relative difference from the plain flight over every
flight and variant, its tolerance FACTOR times that; one that no variant moves at all is an error
(no tolerance can be derived from nothing). A discrete metric (results.EVENTS) may move by one
event, or by the most events a variant moved it if that is more.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import platform
import subprocess
import sys

import results

FACTOR = 10.0
"""Tolerance over spread: the bound the issue sets (at most 10x), taken whole because another
CPU combines its differences in ways one machine's variants only sample."""
PLAIN = "plain"
COMBINED = "all"
VARIANTS = {
    "openblas-sandybridge": {"OPENBLAS_CORETYPE": "Sandybridge"},
    "openblas-prescott": {"OPENBLAS_CORETYPE": "Prescott"},
    "libm-without-fma": {"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA"},
    "fmu-fma": {"QUADCOSIM_FMU_CFLAGS": "-march=native -ffp-contract=fast"},
}
"""name -> environment of each variant besides numpy's (whose targets depend on the CPU)."""
NUMPY_VARIANT = "numpy-baseline"
IN_ALL = (NUMPY_VARIANT, "openblas-sandybridge", "libm-without-fma", "fmu-fma")
"""The variants the combined one sets together (one OpenBLAS core type)."""


def numpy_dispatched() -> list[str]:
    """numpy's SIMD dispatch targets this CPU has (numpy.show_runtime's "found")."""
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    return [target for target in __cpu_dispatch__ if __cpu_features__[target]]


def variants() -> dict[str, dict[str, str]]:
    """name -> environment of every variant flown, the plain flight's ({}) first."""
    found = {PLAIN: {}}
    dispatched = numpy_dispatched()
    if dispatched:
        found[NUMPY_VARIANT] = {"NPY_DISABLE_CPU_FEATURES": " ".join(dispatched)}
    found.update(VARIANTS)
    found[COMBINED] = {k: v for name in IN_ALL for k, v in found.get(name, {}).items()}
    return found


def fingerprint() -> dict:
    """What the variants change, as this process sees it: numpy's SIMD targets, OpenBLAS's core,
    a hash of libm's sin/exp/pow on fixed inputs, the FMU file (named by its build's hash)."""
    import threadpoolctl

    from quadcosim.fmu.build import ensure_fmu

    inputs = [0.001 + 0.37 * k for k in range(2000)]
    values = [(math.sin(x), math.exp(-x / 100.0), math.pow(x, 0.37)) for x in inputs]
    return {
        "numpy_simd": numpy_dispatched(),
        "openblas": sorted(
            {info.get("architecture", "?") for info in threadpoolctl.threadpool_info()}
        ),
        "libm": hashlib.sha256(repr(values).encode()).hexdigest()[:12],
        "fmu": ensure_fmu().name,
    }


def fly_here() -> None:
    """Print this process's fingerprint and flown table as one JSON object on stdout."""
    print(json.dumps({"fingerprint": fingerprint(), "table": results.fly_table()}))


def fly_variant(name: str, environment: dict[str, str]) -> dict:
    """The fingerprint and table of a subprocess flying this checkout under `environment`."""
    env = {**os.environ, **environment}
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(results.ROOT), env.get("PYTHONPATH")]))
    command = [sys.executable, __file__, "--here"]
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"variant {name} ({environment}) failed:\n{done.stderr[-4000:]}")
    return json.loads(done.stdout.splitlines()[-1])


def check_fingerprints(flown: dict[str, dict]) -> None:
    """Every variant changed each part of the fingerprint its environment is for."""
    parts = {
        "NPY_DISABLE_CPU_FEATURES": "numpy_simd",
        "OPENBLAS_CORETYPE": "openblas",
        "GLIBC_TUNABLES": "libm",
        "QUADCOSIM_FMU_CFLAGS": "fmu",
    }
    plain = flown[PLAIN]["fingerprint"]
    for name, run in flown.items():
        for variable in run["environment"]:
            part = parts[variable]
            if run["fingerprint"][part] == plain[part]:
                raise RuntimeError(f"variant {name}: {variable} changed nothing ({part})")


def spread(metric: str, flown: dict[str, dict]) -> dict:
    """The metric's largest difference from the plain flight, relative or for a discrete metric
    in events: over every flight and variant, where it was, and each variant's largest."""
    plain = flown[PLAIN]["table"]
    by_variant, worst, where = {}, 0.0, None
    for name, run in flown.items():
        if name == PLAIN:
            continue
        by_variant[name] = 0.0
        for scenario, controllers in run["table"].items():
            for controller, metrics in controllers.items():
                a, b = plain[scenario][controller][metric], metrics[metric]
                if (a is None) != (b is None):
                    raise RuntimeError(
                        f"{name} changed whether {scenario}/{controller} has {metric}"
                    )
                value = results.difference(scenario, metric, a, b)
                by_variant[name] = max(by_variant[name], value)
                if value > worst:
                    worst, where = value, f"{scenario}/{controller} under {name}"
    return {"spread": worst, "worst": where, "by_variant": by_variant}


def tolerance_of(metric: str, measured: dict) -> dict:
    """The pin's tolerance entry of a metric from its measured spread."""
    if metric in results.EVENTS:
        return {**measured, "events": max(1, int(measured["spread"]))}
    if measured["spread"] == 0.0:
        raise RuntimeError(f"{metric}: no variant moved it, so no tolerance can be derived")
    return {**measured, "relative": FACTOR * measured["spread"]}


def tolerance_block(flown: dict[str, dict]) -> dict:
    """The pin's "tolerance" object: how it was made, the variants, and per metric the spread
    and the tolerance."""
    return {
        "made_by": "python tools/pin_tolerance.py",
        "how": (
            "the table flown under each floating-point variant against the plain flight, on "
            "one machine: relative = factor x spread, the largest relative difference over "
            "every flight and variant; a discrete metric may move by `events` events "
            "(" + "; ".join(f"{m}: {text}" for m, text in results.EVENTS.items()) + ")"
        ),
        "factor": FACTOR,
        "machine": {"cpu": _cpu(), "platform": platform.platform()},
        "variants": {
            name: {"environment": run["environment"], "fingerprint": run["fingerprint"]}
            for name, run in flown.items()
        },
        "metrics": {m: tolerance_of(m, spread(m, flown)) for m in results.PINNED_METRICS},
    }


def _cpu() -> str:
    from quadcosim.scenarios.experiments.compare import machine_info

    return machine_info()["cpu"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--here", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.here:
        fly_here()
        return 0
    if not (sys.platform.startswith("linux") and platform.machine() == "x86_64"):
        print("the variants are x86-64 Linux's (OPENBLAS_CORETYPE, glibc hwcaps)")
        return 1
    flown = {}
    for name, environment in variants().items():
        print(f"flying the table: {name} {environment}", flush=True)
        flown[name] = {"environment": environment, **fly_variant(name, environment)}
    check_fingerprints(flown)
    block = tolerance_block(flown)
    results.write_pin(results.read_pin()["flights"], block)
    for metric, entry in block["metrics"].items():
        print(f"{metric:22s} {json.dumps(entry)}")
    print(f"wrote the tolerances into {results.PIN_FILE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
