#!/usr/bin/env bash
# The PIRL experiments of issue 7 in one command: train pirl / nprl / no-snr / no-ls on the
# training maps, evaluate them and the baselines zero-shot on the test maps (20 seeds), and
# write docs/results.md with its plots.
#
#   bash experiments/pirl_zero_shot.sh [STORES] [WORK]     (with wdtgen[all] installed, on PATH)
#
# STORES  folder of <map>.zarr stores (default stores/; build them with
#         wdtgen build --maps synth-A..synth-U -o stores/)
# WORK    folder for the training runs and evaluations (default runs/)
# Environment: JOBS processes at once (default 2, one per core); TRAIN_MAPS / TEST_MAPS
# (default synth-A..synth-O / synth-P..synth-U); SEEDS (20); TRAIN_ARGS extra train-pirl
# options (e.g. "--targets 2 --max-episodes 8" for a quick rehearsal); OUT (docs/results.md).
# Finished steps are skipped when the command is run again; an interrupted training resumes.
#
# Wall time on the 2-core reference machine: about 1.5 h (training 45 min for nprl's rotation
# schedule, 2 min for the others; each 1,200-episode evaluation 7-12 min).
set -euo pipefail
STORES=${1:-stores}
WORK=${2:-runs}
JOBS=${JOBS:-2}
TRAIN=${TRAIN_MAPS:-synth-A..synth-O}
TEST=${TEST_MAPS:-synth-P..synth-U}
SEEDS=${SEEDS:-20}
TRAIN_ARGS=${TRAIN_ARGS:-}
OUT=${OUT:-docs/results.md}
mkdir -p "$WORK"

train() {  # $1 = reward
    [ -f "$WORK/$1/.done" ] && return
    local resume=()
    [ -f "$WORK/$1/checkpoint.pt" ] && resume=(--resume)
    # shellcheck disable=SC2086  # TRAIN_ARGS is a list of options
    wdtgen train-pirl --stores "$STORES" --maps "$TRAIN" --env standin --max-actions 500 \
        --reward "$1" $TRAIN_ARGS "${resume[@]}" -o "$WORK/$1" 2> "$WORK/$1.log"
    touch "$WORK/$1/.done"
}

evaluate() {  # $1 = name, the rest: --policy arguments
    local name=$1
    shift
    [ -f "$WORK/eval-$name/summary.csv" ] && return
    wdtgen evaluate "$@" --stores "$STORES" --maps "$TEST" --train-maps "$TRAIN" --seeds "$SEEDS" \
        -o "$WORK/eval-$name" > "$WORK/eval-$name.log" 2>&1
}

export -f train evaluate
export STORES WORK TRAIN TEST SEEDS TRAIN_ARGS
printf '%s\n' nprl pirl no-snr no-ls | xargs -P "$JOBS" -I{} bash -c 'train {}'
{
    for r in pirl nprl no-snr no-ls; do echo "$r --policy $WORK/$r/$r.pt"; done
    echo "wan --policy wan"
    echo "vslam --policy oracle --policy vslam"
} | xargs -P "$JOBS" -L1 bash -c 'evaluate "$@"' _
evals=()
for e in pirl nprl no-snr no-ls wan vslam; do evals+=(--eval "$WORK/eval-$e"); done
wdtgen pirl-results --runs "$WORK/pirl" --runs "$WORK/nprl" --runs "$WORK/no-snr" \
    --runs "$WORK/no-ls" "${evals[@]}" --stores "$STORES" --map "${TEST%%..*}" -o "$OUT"
