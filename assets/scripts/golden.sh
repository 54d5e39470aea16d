#!/usr/bin/env bash
# Every shipped scenario and show flown on the CPU into OUT/<name>/ (metrics, telemetry,
# safety, plan, trajectories, .skyc, Skybrush CSV), then with timing fields removed
# (OUT/<name>/*.norm), so two trees from two commits compare with `diff -r`:
#   assets/scripts/golden.sh target/release/swarmlight /tmp/before
#   (change the code, build)
#   assets/scripts/golden.sh target/release/swarmlight /tmp/after
#   diff -r -x '*.json' /tmp/before /tmp/after   # the .norm copies stand for the JSON
# SKIP (space-separated names) leaves cases out, e.g. SKIP="record_16k logo_10k".
set -euo pipefail
bin=${1:?usage: golden.sh BINARY OUT}
out=${2:?usage: golden.sh BINARY OUT}
mkdir -p "$out"
skip=" ${SKIP:-} "
for f in assets/scenarios/*.toml; do
  n=$(basename "$f" .toml)
  [[ $skip == *" $n "* ]] && continue
  "$bin" run "$f" --out "$out/$n" --backend cpu --quiet >"$out/$n.log" 2>&1 || echo "exit $?" >>"$out/$n.log"
done
for f in assets/shows/*.toml; do
  n=$(basename "$f" .toml)
  [[ $skip == *" $n "* ]] && continue
  "$bin" show "$f" --out "$out/$n" --backend cpu --skyc --skybrush-csv --quiet >"$out/$n.log" 2>&1 || echo "exit $?" >>"$out/$n.log"
done
# Timing fields (seconds of wall time, rates, dates) are dropped from the JSON and the logs.
python3 - "$out" <<'PY'
import json, pathlib, re, sys
TIMING = re.compile(r"(^|_)(seconds|secs|wall|elapsed|per_s|rate_per_s|steps_per_s|drone_steps_per_s|timing|timings|phases|created|date|version|commit)($|_)")
def clean(x):
    if isinstance(x, dict):
        return {k: clean(v) for k, v in x.items() if not TIMING.search(k) and not k.endswith("_s_wall")}
    if isinstance(x, list):
        return [clean(v) for v in x]
    return x
root = pathlib.Path(sys.argv[1])
for p in root.rglob("*.json"):
    p.with_suffix(".norm").write_text(json.dumps(clean(json.loads(p.read_text())), indent=1, sort_keys=True))
for p in root.glob("*.log"):
    text = re.sub(r"[0-9.]+e?[0-9]* ?(s|µs|us|ms)\b|[0-9.]+e[0-9]+ drone-steps/s|in [0-9.]+ s", "T", p.read_text())
    p.write_text(text)
PY
