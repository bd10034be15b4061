#!/bin/sh
# The fine-tuning comparison (the paper's Table 3 at small scale; docs/benchmarks.md, docs/finetune.md):
# every 5th prompt of prompts/ (40 of the 200: 4 per category in distribution, 20 out of it), the
# embedded base model with one BM25-retrieved example against the same model with the adapter of
# `pcgc finetune`, under free decoding (the paper's setting) and under scoped decoding, in one report.
#
#   tools/finetune_compare.sh SHARD ADAPTER REPORT      SHARD: 1, 2, 3 or 4 (or all)
#
# Each shard runs in under 2 hours on 2 cores. eval-llm resumes per prompt and mode from
# REPORT/results.jsonl, so a shard that was stopped is finished by running it again, and the shards
# can run in any order. No repair round is given (--repairs 0): the figure is the first try's,
# as in the paper. Every run rewrites REPORT/report.md from all the rows so far.
set -eu
[ $# -eq 3 ] || { echo "usage: tools/finetune_compare.sh 1|2|3|4|all ADAPTER REPORT" >&2; exit 2; }
SHARD=$1 ADAPTER=$2 REPORT=$3
PCGC=${PCGC:-.venv/bin/pcgc}
SPLITS="prompts/in_distribution.txt prompts/out_of_distribution.txt"
COMMON="--every 5 --repairs 0 --no-render --out $REPORT"
BASE="--examples 1 --example-chars 2500"   # what the window and one CPU's prompt time allow the base

run() { echo "finetune_compare: pcgc eval-llm $*" >&2; $PCGC eval-llm "$@"; }

shard() {
  case $1 in
    1) run $SPLITS $COMMON --modes none,scoped --lora "$ADAPTER" ;;                  # tuned: short answers
    2) run $SPLITS $COMMON --modes scoped $BASE ;;                                   # base, scoped: ~30 s a prompt
    3) run prompts/in_distribution.txt $COMMON --modes none $BASE ;;                 # base, free: up to 1,024 tokens
    4) run prompts/out_of_distribution.txt $COMMON --modes none $BASE ;;
    *) echo "finetune_compare: no shard '$1' (1-4)" >&2; exit 2 ;;
  esac
}

if [ "$SHARD" = all ]; then for s in 1 2 3 4; do shard $s; done; else shard "$SHARD"; fi
