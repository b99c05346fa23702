#!/usr/bin/env bash
# The PIRL study in one command: build any missing stores, train PIRL (3 seeds), NPRL and both
# ablations on the Gibson training maps A..O, evaluate every policy zero-shot on the Gibson test
# maps P..U (20 seeds), repeat the main comparison on the procedural catalogue (train synth-A..O,
# test synth-P..U), and regenerate docs/results.md.
#
#   WDTGEN_MAPS_DIR=../shared/data/gibson-topdown bash experiments/pirl_study.sh [STORES] [WORK]
#
# STORES  folder of <map>.zarr stores (default stores/); missing stores are built (resumable)
# WORK    folder of training runs and evaluations (default runs/)
# Environment: JOBS processes at once (default 2, one per core); SEEDS (20); NPRL_ROTATION_MAX
# (default 1: the tasks NPRL revisits after each main task, 299 stages and 46 min on the shared
# 2 cores; the study's floor((k + 1) / 2)
# makes 5,775 stages for 150 tasks); TRAIN_ARGS extra train-pirl options for every run (e.g.
# "--targets 2 --max-episodes 8" for a rehearsal); BUILD_ARGS extra build options (e.g.
# "--set extract.detect_db=none" for the stores of docs/results.md); SKIP_BUILD=1 uses STORES as
# they are (stores written by an earlier version, which `wdtgen build` refuses to overwrite
# without --overwrite); OUT (docs/results.md).
# Every step is skipped when its output exists; an interrupted training resumes from its
# checkpoint, an interrupted build from its last unit, an interrupted evaluation reruns.
set -euo pipefail
STORES=${1:-stores}
WORK=${2:-runs}
JOBS=${JOBS:-2}
SEEDS=${SEEDS:-20}
NPRL_ROTATION_MAX=${NPRL_ROTATION_MAX:-1}
TRAIN_ARGS=${TRAIN_ARGS:-}
BUILD_ARGS=${BUILD_ARGS:-}
OUT=${OUT:-docs/results.md}
if [ -z "${WDTGEN_MAPS_DIR:-}" ]; then
    echo "set WDTGEN_MAPS_DIR to the folder of the Gibson top-down maps (e.g. ../shared/data/gibson-topdown)" >&2
    exit 2
fi
mkdir -p "$STORES" "$WORK"

# 1. stores (wdtgen build skips complete stores and resumes partial ones)
if [ -z "${SKIP_BUILD:-}" ]; then
    # shellcheck disable=SC2086  # BUILD_ARGS is a list of options
    wdtgen build --maps A..U -o "$STORES" --no-progress $BUILD_ARGS > "$WORK/build-gibson.log" 2>&1
    # shellcheck disable=SC2086
    wdtgen build --maps synth-A..synth-U -o "$STORES" --no-progress $BUILD_ARGS \
        > "$WORK/build-synth.log" 2>&1
fi

# 2. training
train() {  # $1 = run name, $2 = maps, the rest: train-pirl options
    local name=$1 maps=$2
    shift 2
    [ -f "$WORK/$name/.done" ] && return
    local resume=()
    [ -f "$WORK/$name/checkpoint.pt" ] && resume=(--resume)
    # shellcheck disable=SC2086  # TRAIN_ARGS is a list of options
    wdtgen train-pirl --stores "$STORES" --maps "$maps" "$@" $TRAIN_ARGS "${resume[@]}" \
        -o "$WORK/$name" > "$WORK/$name.log" 2>&1
    touch "$WORK/$name/.done"
}
export -f train
export STORES WORK TRAIN_ARGS
{
    echo "pirl-s0 A..O --reward pirl --seed 0"
    echo "pirl-s1 A..O --reward pirl --seed 1"
    echo "pirl-s2 A..O --reward pirl --seed 2"
    echo "nprl A..O --reward nprl --set rotation_max=$NPRL_ROTATION_MAX --set net.prior_logit=0 --set net.ls_trunk=false"
    echo "no-snr A..O --reward no-snr"
    echo "no-ls-s0 A..O --reward no-ls --seed 0"
    echo "no-ls-s1 A..O --reward no-ls --seed 1"
    echo "no-ls-s2 A..O --reward no-ls --seed 2"
    echo "synth-pirl synth-A..synth-O --reward pirl --seed 0"
} | xargs -P "$JOBS" -L1 bash -c 'train "$@"' _

# 3. zero-shot evaluation (each policy in its own folder; the oracle comes with every one). The
# run folder names a learned policy in the tables (pirl-s0/pirl.pt -> pirl-s0), and the report
# groups <base>-s<k> as "<base> (k seeds)".
evaluate() {  # $1 = folder name, $2 = test maps, $3 = training maps, the rest: --policy ...
    local name=$1 maps=$2 train_maps=$3
    shift 3
    [ -f "$WORK/eval/$name/summary.csv" ] && return
    wdtgen evaluate --policy oracle "$@" --stores "$STORES" --maps "$maps" \
        --train-maps "$train_maps" --seeds "$SEEDS" --no-progress -o "$WORK/eval/$name" \
        > "$WORK/eval/$name.log" 2>&1
}
export -f evaluate
export SEEDS
mkdir -p "$WORK/eval"
{
    for r in pirl-s0 pirl-s1 pirl-s2 nprl no-snr no-ls-s0 no-ls-s1 no-ls-s2; do
        kind=${r%-s[0-9]}
        echo "gibson-$r P..U A..O --policy $WORK/$r/$kind.pt"
    done
    echo "gibson-wan P..U A..O --policy wan"
    echo "gibson-wan-aoa P..U A..O --policy wan-aoa"
    echo "gibson-vslam P..U A..O --policy vslam"
    echo "gibson-heading-oracle P..U A..O --policy heading-oracle"
    echo "synth-pirl synth-P..synth-U synth-A..synth-O --policy $WORK/synth-pirl/pirl.pt"
    echo "synth-wan synth-P..synth-U synth-A..synth-O --policy wan"
    echo "synth-wan-aoa synth-P..synth-U synth-A..synth-O --policy wan-aoa"
    echo "synth-vslam synth-P..synth-U synth-A..synth-O --policy vslam"
    echo "synth-heading-oracle synth-P..synth-U synth-A..synth-O --policy heading-oracle"
} | xargs -P "$JOBS" -L1 bash -c 'evaluate "$@"' _

# 4. the report
gibson=()
for d in "$WORK"/eval/gibson-*/; do gibson+=(--eval "$d"); done
synth=()
for d in "$WORK"/eval/synth-*/; do synth+=(--secondary-eval "$d"); done
runs=()
for r in pirl-s0 pirl-s1 pirl-s2 nprl no-snr no-ls-s0 no-ls-s1 no-ls-s2 synth-pirl; do runs+=(--runs "$WORK/$r"); done
wdtgen pirl-results "${runs[@]}" "${gibson[@]}" "${synth[@]}" --stores "$STORES" \
    --map Woonsocket -o "$OUT"
