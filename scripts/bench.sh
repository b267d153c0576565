#!/usr/bin/env bash
# One benchmark run into bench/results/, as `make bench` does it:
#   scripts/bench.sh NAME SCRIPT [ARGS...]
# runs bench/SCRIPT.py ARGS with the venv's Python and writes what it prints (JSON) to
# bench/results/NAME.json, and the command, its wall time and the date to NAME.meta.json.
# The output goes to a temporary file first and is moved into place only when the run
# succeeded, so a failed or interrupted run leaves the last good result as it was.
set -euo pipefail
cd "$(dirname "$0")/.."

name=$1
script=$2
shift 2
python=${PYTHON:-.venv/bin/python}
results=bench/results
mkdir -p "$results"
tmp=$(mktemp "$results/.$name.XXXXXX")
trap 'rm -f "$tmp"' EXIT

echo "== bench/$script.py $* > $results/$name.json" >&2
start=$(date +%s)
if ! "$python" "bench/$script.py" "$@" >"$tmp"; then
    echo "bench/$script.py failed; $results/$name.json is left as it was" >&2
    exit 1
fi
seconds=$(( $(date +%s) - start ))
"$python" - "$tmp" <<'EOF'
import json, sys
json.load(open(sys.argv[1]))  # what a benchmark prints must be one JSON document
EOF
mv "$tmp" "$results/$name.json"
"$python" - "$results/$name.meta.json" "$seconds" "bench/$script.py" "$@" <<'EOF'
import datetime, json, shlex, sys
path, seconds, *command = sys.argv[1:]
meta = {"command": shlex.join(command), "wall_s": int(seconds),
        "finished": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")}
open(path, "w").write(json.dumps(meta, indent=2) + "\n")
EOF
