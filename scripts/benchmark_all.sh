#!/usr/bin/env bash
# The whole benchmark behind docs/results/ (every table of conf/benchmark.yaml, then every
# page) at one commit, on machines that may not outlive it. Run it again, on this machine or
# a new one, and it goes on where it stopped:
#
#   scripts/benchmark_all.sh [OUTPUT_DIR]          (default: runs/benchmark)
#
# 1. a git worktree at the benchmark's commit (results/benchmarks/*/benchmark.json, else
#    BENCHMARK_COMMIT, else HEAD) is made if it is not there;
# 2. `harness archive restore=true` puts every run kept in results/benchmarks/ back into
#    OUTPUT_DIR and its MLflow store, and every finished page's published files into the
#    worktree (nothing is done for a run already there);
# 3. the worktree runs `harness benchmark` table by table, then the pages: the runs come
#    from that commit whatever this checkout is at;
# 4. every ARCHIVE_EVERY seconds (300) this checkout's `harness archive` adds the runs and
#    pages that have finished to results/benchmarks/, and with COMMIT_ARCHIVE=1 commits
#    that folder alone (each run's files are written once, so each commit adds only new
#    runs).
# TABLES= (a list, or empty) and PAGES=0 choose what runs. Logs: OUTPUT_DIR/benchmark_all.log
# and OUTPUT_DIR/bench_<table>.log.
set -euo pipefail
REPO=$(cd "$(dirname "$0")/.." && pwd)
OUT=$(realpath -m "${1:-$REPO/runs/benchmark}")
ARCHIVE=$REPO/results/benchmarks
TABLES=${TABLES-"univtac_pybullet over_act_pybullet physical_pybullet univtac_others"}
PAGES=${PAGES:-1}  # 0: the tables only
mkdir -p "$OUT"
LOG=$OUT/benchmark_all.log
say() { echo "$(date -u +%FT%TZ) $*" | tee -a "$LOG"; }

commit=${BENCHMARK_COMMIT:-}
for state in "$ARCHIVE"/*/benchmark.json; do
  [ -e "$state" ] || continue
  found=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["commit"])' "$state")
  if [ -n "$commit" ] && [ "$found" != "$commit" ]; then
    say "refusing: $state was started at $found, not $commit"; exit 2
  fi
  commit=$found
done
commit=${commit:-$(git -C "$REPO" rev-parse HEAD)}
WORKTREE=${WORKTREE:-$OUT/code-${commit:0:10}}

[ -d "$WORKTREE" ] || git -C "$REPO" worktree add --detach "$WORKTREE" "$commit" >> "$LOG" 2>&1
[ -d "$ARCHIVE" ] && harness archive restore=true "archive=$ARCHIVE" "output_dir=$OUT" \
  "worktree=$WORKTREE" >> "$LOG" 2>&1
say "benchmark at $commit in $WORKTREE, output $OUT"

archive_now() {
  harness archive "archive=$ARCHIVE" "output_dir=$OUT" "worktree=$WORKTREE" >> "$LOG" 2>&1 || return 0
  if [ "${COMMIT_ARCHIVE:-0}" = 1 ] && [ -n "$(git -C "$REPO" status --porcelain -- results/benchmarks)" ]; then
    git -C "$REPO" add results/benchmarks
    git -C "$REPO" commit -q -m "results/benchmarks: the benchmark's finished runs so far (harness archive)" \
      -- results/benchmarks >> "$LOG" 2>&1 || true
  fi
}

(cd "$WORKTREE" && export PYTHONPATH=$WORKTREE && set +e
 for t in $TABLES; do
   say "table $t"
   python -m harness benchmark "table=$t" "output_dir=$OUT" >> "$OUT/bench_$t.log" 2>&1
   say "table $t: exit $?"
 done
 if [ "$PAGES" = 1 ]; then
   say "pages"
   python -m harness benchmark "pages=[all]" "output_dir=$OUT" >> "$OUT/bench_pages.log" 2>&1
   say "pages: exit $?"
 fi) &
runner=$!
trap 'pkill -P "$runner"; kill "$runner"' INT TERM  # its benchmark child, and it
while kill -0 "$runner" 2>/dev/null; do
  sleep "${ARCHIVE_EVERY:-300}" & wait $! || true
  archive_now
done
archive_now
say "done"
