"""The flight executor: FlightSpecs flown in this process, on local workers or on a Dask cluster.

A layer of its own between one flight (fly.py, simulate.py) and what flies many (run, compare,
campaigns, the benchmarks): it imports no output module, experiment or campaign (pyproject's
import-linter contracts). flight_spec.py what to fly; flight_worker.py the one in-process flyer
(FlightWorker, run_flight) and worker_kit.py what a worker elsewhere needs; landed.py what every
executor takes and hands back; in_process.py, process_pool.py (with stop_flag.py) and
dask_cluster.py the three executors; spool.py a finish that hands results back as files.
"""
