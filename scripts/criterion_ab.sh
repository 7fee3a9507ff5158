#!/usr/bin/env bash
# Criterion medians of the working tree against another commit, side by side
# in one run: each benchmark matching FILTER runs on BASE, then here,
# alternating, for ROUNDS rounds, so that the machine's drift touches both.
#
#   scripts/criterion_ab.sh BASE [FILTER] [ROUNDS]
#   scripts/criterion_ab.sh 102dd54 '^solve/chain5/' 2
#
# BASE is built in a worktree under $TMPDIR with its own target directory
# (the first build takes minutes). Prints one markdown row per benchmark and
# round: the two medians (criterion's middle estimate, 10 samples) and
# their ratio, here / BASE.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BASE="${1:?usage: scripts/criterion_ab.sh BASE [FILTER] [ROUNDS]}"
FILTER="${2:-^solve/chain5/}"
ROUNDS="${3:-2}"
TMP="${TMPDIR:-/tmp}"
WT="$TMP/criterion-ab-$(git -C "$ROOT" rev-parse --short "$BASE")"
[ -d "$WT" ] || git -C "$ROOT" worktree add -f --detach "$WT" "$BASE" >&2

# The bench executable cargo built (its path is printed on stderr).
bench_bin() {
    (cd "$1" && CARGO_TARGET_DIR="$2" cargo bench -p spacetime --bench speed --no-run 2>&1) |
        sed -n 's/.*Executable benches\/speed.rs (\(.*\))/\1/p' | tail -n 1
}
OLD="$(bench_bin "$WT" "$WT/target")"
NEW="$(bench_bin "$ROOT" "$ROOT/target")"
case "$NEW" in /*) ;; *) NEW="$ROOT/$NEW" ;; esac
case "$OLD" in /*) ;; *) OLD="$WT/$OLD" ;; esac

median() { # binary, benchmark id, criterion home
    CRITERION_HOME="$3" "$1" --bench "^$2\$" --sample-size 10 --measurement-time 2 \
        --warm-up-time 1 --noplot 2>/dev/null |
        sed -n 's/.*time: *\[[^ ]* [^ ]* \([^ ]*\) \([^ ]*\) .*/\1 \2/p' | head -n 1
}
ms() { # "value unit" → milliseconds
    awk '{ v = $1; if ($2 == "s") v *= 1000; else if ($2 == "µs" || $2 == "us") v /= 1000; else if ($2 == "ns") v /= 1e6; printf "%.4g", v }'
}

cd "$ROOT/crate"
mapfile -t IDS < <("$NEW" --bench --list 2>/dev/null | sed -n 's/: benchmark$//p' | grep -E "$FILTER")
echo "| benchmark | round | $BASE ms | here ms | here / $BASE |"
echo "|---|---|---|---|---|"
for round in $(seq 1 "$ROUNDS"); do
    for id in "${IDS[@]}"; do
        a="$(median "$OLD" "$id" "$TMP/criterion-ab-old" | ms)"
        b="$(median "$NEW" "$id" "$TMP/criterion-ab-new" | ms)"
        r="$(awk -v a="$a" -v b="$b" 'BEGIN { if (a > 0) printf "%.2f", b / a; else print "–" }')"
        echo "| $id | $round | $a | $b | $r |"
    done
done
