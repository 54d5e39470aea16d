#!/usr/bin/env bash
# Every shipped scenario and show flown on the CPU into OUT/<name>/ (metrics, telemetry,
# safety, plan, trajectories, .skyc, Skybrush CSV), then with timing fields removed
# (OUT/<name>/*.norm), so two trees from two commits compare with `diff -r`:
#   assets/scripts/golden.sh target/release/swarmlight /tmp/before
#   (change the code, build)
#   assets/scripts/golden.sh target/release/swarmlight /tmp/after
#   diff -r -x '*.json' /tmp/before /tmp/after   # the .norm copies stand for the JSON
# SKIP (space-separated names) leaves cases out, e.g. SKIP="record_16k logo_10k";
# NORMALISE_ONLY=1 redoes the .norm copies of a tree already flown.
set -euo pipefail
bin=${1:?usage: golden.sh BINARY OUT}
out=${2:?usage: golden.sh BINARY OUT}
mkdir -p "$out"
skip=" ${SKIP:-} "
if [[ ${NORMALISE_ONLY:-0} == 1 ]]; then skip_fly=1; else skip_fly=0; fi
for f in $( ((skip_fly)) || echo assets/scenarios/*.toml); do
  n=$(basename "$f" .toml)
  [[ $skip == *" $n "* ]] && continue
  "$bin" run "$f" --out "$out/$n" --backend cpu --quiet >"$out/$n.log" 2>&1 || echo "exit $?" >>"$out/$n.log"
done
for f in $( ((skip_fly)) || echo assets/shows/*.toml); do
  n=$(basename "$f" .toml)
  [[ $skip == *" $n "* ]] && continue
  "$bin" show "$f" --out "$out/$n" --backend cpu --skyc --skybrush-csv --quiet >"$out/$n.log" 2>&1 || echo "exit $?" >>"$out/$n.log"
done
# Timing fields (seconds of wall time, rates, dates) are dropped from the JSON and the logs.
python3 - "$out" <<'PY'
import json, pathlib, re, sys
# Wall-clock fields: the run's and the planner's timings (phases.json is all of them).
TIMING = re.compile(r"(^|_)(seconds|secs|wall|elapsed|per_s|timing|timings|phases|created|date|version|commit)($|_)")
PHASES = {"planning_s", "assignment_s", "closest_approach_s", "export_s", "flight_s", "formation_s",
          "plan_check_s", "planning_other_s", "setup_s", "total_s"}
def clean(x):
    if isinstance(x, dict):
        return {k: clean(v) for k, v in x.items() if not TIMING.search(k) and k not in PHASES}
    if isinstance(x, list):
        return [clean(v) for v in x]
    return x
root = pathlib.Path(sys.argv[1])
for p in root.rglob("*.json"):
    p.with_suffix(".norm").write_text(json.dumps(clean(json.loads(p.read_text())), indent=1, sort_keys=True))
for p in root.glob("*.log"):
    text = re.sub(r"[0-9.]+e?[0-9]* ?(s|µs|us|ms)\b|[0-9.]+e[0-9]+ drone-steps/s|in [0-9.]+ s", "T", p.read_text())
    text = text.replace(str(root), "OUT")
    p.write_text(text)
PY
