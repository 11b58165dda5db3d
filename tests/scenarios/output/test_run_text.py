"""The end-of-run text of `quadcosim run` / `sim`: n/a where a metric does not apply."""

import math

from quadcosim.scenarios.experiments.run import prepare_scenario, run_flight
from quadcosim.scenarios.output.run_text import format_run


def metric_line(text: str, name: str) -> str:
    (line,) = [line for line in text.splitlines() if line.split()[:1] == [name]]
    return line.split(maxsplit=1)[1]


def test_a_flight_without_an_mpc_solve_shows_no_trigger_rate() -> None:
    scenario = prepare_scenario("figure8", duration_s=0.2)
    pid = run_flight(scenario, "pid")
    assert pid.metrics["mpc_trigger_rate"] == 0.0  # the metric keeps its number
    text = format_run(pid, [])
    assert metric_line(text, "mpc_trigger_rate") == "n/a"
    assert metric_line(text, "mpc_solve_ms_mean") == "n/a"


def test_a_flight_with_mpc_solves_shows_its_trigger_rate() -> None:
    parallel = run_flight(prepare_scenario("figure8", duration_s=0.2), "parallel")
    rate = parallel.metrics["mpc_trigger_rate"]
    assert 0.0 < rate <= 1.0 and not math.isnan(parallel.metrics["mpc_solve_ms_mean"])
    assert metric_line(format_run(parallel, []), "mpc_trigger_rate") == f"{100.0 * rate:.1f} %"
