#!/usr/bin/env bash
# The test gate under load: run the whole suite ROUNDS times in a row (default 5) while two
# busy-loop processes keep both cores of this 2-core machine busy. Every round must pass.
#
#   . .venv/bin/activate && bench/loaded_suite.sh [ROUNDS]
#
# The busy loops are started and stopped here (and bounded by `timeout` even if this script is
# killed); each round is bounded by ROUND_TIMEOUT_S (default 1200). Prints a table and writes
# bench/results/loaded_suite.json (RESULTS=FILE for another file). Exit code 0 only when every
# round passed. To run the suite with SIGINT ignored, as `nohup`, a background job or some CI
# runners start it, start this script so: bash -c "trap '' INT; exec bench/loaded_suite.sh 1"
# (a shell cannot undo an ignored signal, so the suite inherits it; the JSON records it).
set -uo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-5}
round_timeout_s=${ROUND_TIMEOUT_S:-1200}
load_processes=${LOAD_PROCESSES:-2}
python=$(command -v python)
results=${RESULTS:-bench/results/loaded_suite.json}
log_dir=$(mktemp -d)

loads=()
stop_loads() {
    for pid in "${loads[@]}"; do kill "$pid" 2>/dev/null; done
    wait 2>/dev/null
}
trap stop_loads EXIT INT TERM
for _ in $(seq "$load_processes"); do
    timeout $((rounds * round_timeout_s + 60)) "$python" -c 'while True: pass' &
    loads+=($!)
done

rows=()
failed=0
for round in $(seq "$rounds"); do
    start_ns=$(date +%s%N)
    timeout "$round_timeout_s" "$python" -m pytest -q -p no:cacheprovider >"$log_dir/round$round.log" 2>&1
    rc=$?
    wall_s=$(( ($(date +%s%N) - start_ns) / 1000000000 ))
    summary=$(grep -E '^(=+ )?[0-9]+ (passed|failed)' "$log_dir/round$round.log" | tail -1 | tr -d '=' | xargs)
    [ "$rc" -eq 0 ] || failed=$((failed + 1))
    rows+=("$round|$rc|$wall_s|$summary")
    echo "round $round: exit $rc, $wall_s s, $summary"
    [ "$rc" -eq 0 ] || grep -E '^(FAILED|ERROR)' "$log_dir/round$round.log" | head -20
done
stop_loads
trap - EXIT

"$python" - "$results" "$load_processes" "${rows[@]}" <<'PY'
import json, os, platform, signal, statistics, subprocess, sys
from datetime import UTC, datetime
path, loads, rows = sys.argv[1], int(sys.argv[2]), [r.split("|", 3) for r in sys.argv[3:]]
sigint_ignored = signal.getsignal(signal.SIGINT) == signal.SIG_IGN
commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                        text=True).stdout.strip()
rounds = [{"round": int(r), "exit_code": int(rc), "wall_s": round(float(s), 1), "summary": text}
          for r, rc, s, text in rows]
walls = [r["wall_s"] for r in rounds]
document = {"what": "the whole test suite, rounds in a row, with busy loops on every core",
            "command": "bench/loaded_suite.sh", "load_processes": loads,
            "cpu_count": os.cpu_count(), "machine": platform.platform(),
            "sigint_ignored": sigint_ignored, "commit": commit,
            "date_utc": datetime.now(UTC).isoformat(timespec="seconds"),
            "passed_rounds": sum(r["exit_code"] == 0 for r in rounds), "rounds": rounds,
            "wall_s": {"min": min(walls), "median": statistics.median(walls), "max": max(walls)}}
with open(path, "w", encoding="utf-8") as stream:
    json.dump(document, stream, indent=1)
    stream.write("\n")
print(f"\n| round | exit | wall s | summary |\n|---|---|---|---|")
for r in rounds:
    print(f"| {r['round']} | {r['exit_code']} | {r['wall_s']:.0f} | {r['summary']} |")
print(f"\n{document['passed_rounds']} of {len(rounds)} rounds passed with {loads} busy loops "
      f"on {os.cpu_count()} cores{', SIGINT ignored' if sigint_ignored else ''}; wrote {path}")
PY
echo "logs: $log_dir"
[ "$failed" -eq 0 ]
