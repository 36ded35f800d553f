#!/usr/bin/env bash
# The long fuzz run of the public Python API (python/tests/test_fuzz.py, hypothesis
# profile "long", >= 1e5 calls; CI runs the same file with the short "ci" profile) and
# the counts: calls, results returned, and each named error; any other exception (a
# panic, a bare ValueError) fails its test and is counted as "unexpected ...".
#
#   scripts/fuzz.sh                  # with the python3 whose flexrobot is built
#   PYTHON=/path/to/venv/bin/python PYTHONPATH=python scripts/fuzz.sh
#   scripts/fuzz.sh -k filter        # extra arguments go to pytest
#
# Failing examples are kept in .hypothesis/ and tried first on the next run.
set -uo pipefail
cd "$(dirname "$0")/.."
python=${PYTHON:-python3}
counts=$(mktemp --suffix=.json)
trap 'rm -f "$counts"' EXIT
start=$(date +%s)

FLEXROBOT_FUZZ_COUNTS="$counts" "$python" -X faulthandler -m pytest python/tests/test_fuzz.py \
    -q -p no:cacheprovider --hypothesis-profile=long "$@"
status=$?

echo "== fuzz counts ($(( $(date +%s) - start )) s)"
if [ -s "$counts" ]; then
    "$python" - "$counts" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))
calls, returned = c.pop("calls", 0), c.pop("returned", 0)
print(f"{'calls':<40}{calls:>10}")
print(f"{'returned a result':<40}{returned:>10}")
for name, n in sorted(c.items(), key=lambda kv: (kv[0].startswith("unexpected"), -kv[1])):
    print(f"{name:<40}{n:>10}")
if not any(k.startswith("unexpected") for k in c):
    print(f"{'unexpected exceptions (panics, ...)':<40}{0:>10}")
PY
else
    echo "no counts written: pytest did not finish (exit status $status)"
fi
if [ "$status" -gt 128 ]; then
    echo "== the interpreter crashed (signal $(( status - 128 )))"
fi
exit "$status"
