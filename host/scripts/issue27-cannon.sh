#!/usr/bin/env bash
# Issue 27.4's cannon comparison: `bash host/scripts/issue27-cannon.sh BIN WORKDIR [TRIALS [SHOTS]]`.
# Every learner tuned by `metaprim tune` with the same budget (TRIALS trials, default 30, on the
# tuning seeds 1001..1005, SHOTS shots per study, default 3000), then its best settings and its
# untuned defaults run 10 times on held-out runs (`--seed 1 --runs 10`, whose streams no tuning
# seed uses; `ONLY="ccmaes-affine ..."` limits it to those). Prints one table row per learner: median and IQR of the final cost over the
# optimum, the median shots to 5 % (from which the curve stays within 5 % to the end) and how
# many of the 10 runs get there, and the wall time of the tuning.
set -u
BIN=$(realpath "$1"); W=$2; TRIALS=${3:-30}; SHOTS=${4:-3000}
mkdir -p "$W"; cd "$W" || exit 1
# name algo fixed-options...
CONFIGS=(
  "crkr crkr"
  "rwr rwr"
  "fd fd"
  "creps-affine creps --creps-features affine"
  "creps-quadratic creps --creps-features quadratic"
  "ccmaes-affine ccmaes --ccmaes-features affine"
  "ccmaes-quadratic ccmaes --ccmaes-features quadratic"
)
row() { # row NAME DIR WALL
  python3 - "$1" "$2/summary.json" "$3" <<'PY'
import json, statistics, sys
name, path, wall = sys.argv[1], sys.argv[2], sys.argv[3]
s = json.load(open(path))
ex = sorted(100 * r["final_excess_over_optimum"] for r in s["runs"])
q = statistics.quantiles(ex, n=4, method="inclusive")
s5 = [r["shots_to_5pct"] for r in s["runs"]]
got = [x for x in s5 if x is not None]
med5 = s["median"]["shots_to_5pct"]
print(f"| {name} | {q[1]:+.2f} % | {q[0]:+.2f} .. {q[2]:+.2f} % | {'never' if med5 is None else int(med5)} | {len(got)}/10 | {wall} |")
PY
}
echo "| learner | median final over optimum | IQR | median shots to 5 % | runs within 5 % to the end | tuning wall time |"
echo "|---|---|---|---|---|---|"
for c in "${CONFIGS[@]}"; do
  set -- $c; name=$1; algo=$2; shift 2; fixed=("$@")
  # ONLY="name ..." runs only those configurations.
  if [ -n "${ONLY:-}" ] && [[ " $ONLY " != *" $name "* ]]; then continue; fi
  t0=$(date +%s)
  if [ ! -e "tune-$name/tuned.json" ] || ! grep -q '"complete": true' "tune-$name/tuned.json"; then
    "$BIN" tune cannon --algo "$algo" --trials "$TRIALS" --tune-seeds 1001..1005 --seed 1 \
      --out "tune-$name" -- --shots "$SHOTS" "${fixed[@]}" > "tune-$name.log" 2>&1 || { echo "tune $name failed"; continue; }
  fi
  wall="$(( $(date +%s) - t0 )) s"
  for v in tuned defaults; do
    # The tuned run reads the tune's settings file (every option of the best trial).
    opts=("${fixed[@]}"); [ $v = tuned ] && opts+=(--settings "tune-$name/tuned.json")
    [ -e "eval-$name-$v/summary.json" ] || "$BIN" cannon --algo "$algo" "${opts[@]}" --shots "$SHOTS" \
      --runs 10 --seed 1 --out "eval-$name-$v" > "eval-$name-$v.log" 2>&1
    row "$name, $v" "eval-$name-$v" "$([ $v = tuned ] && echo "$wall" || echo -)"
  done
  echo "  $name tuned: $(grep -o '"objective": [^,]*' "tune-$name/tuned.json")" >&2
done
