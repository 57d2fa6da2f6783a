#!/usr/bin/env bash
# Start or resume this study's two runs (and a pool filler for their shared synthetic pairs) in the
# background, each on one thread, up to STEPS optimizer steps in total:
#   bash experiments/real-posed-training/campaign.sh 1200                 # real-mixed and real-control
#   bash experiments/real-posed-training/campaign.sh 1200 real-single     # the named runs only
# A run with a checkpoint in runs/ resumes from it; one without takes the committed checkpoint of
# this folder (checkpoints/<run>/) if there is one, else starts from the shipped indoor weights.
# Logs: runs/<run>.log and runs/pool-filler.log. Stop with: pkill -f 'riga train --config experiments/real-posed'
set -euo pipefail
cd "$(dirname "$0")/../.."
STEPS=${1:?usage: campaign.sh STEPS [real-mixed|real-control|real-single ...]}
shift
RUNS=("$@")
[ ${#RUNS[@]} -gt 0 ] || RUNS=(real-mixed real-control)
HERE=experiments/real-posed-training
mkdir -p runs
export OMP_NUM_THREADS=1 RIGA_THREADS=1
start() {  # run-name config
  local name=$1 cfg=$2 args
  if [ ! -f "runs/$name/checkpoints/latest.txt" ] && [ -f "$HERE/checkpoints/$name/latest.txt" ]; then
    mkdir -p "runs/$name/checkpoints"
    cp -r "$HERE/checkpoints/$name/." "runs/$name/checkpoints/"
    [ -f "$HERE/checkpoints/$name/train_log.csv" ] && cp "$HERE/checkpoints/$name/train_log.csv" "runs/$name/"
  fi
  if [ -f "runs/$name/checkpoints/latest.txt" ]; then
    args=(--resume)
  else
    args=(--init-weights src/riga/weights/riga-indoor.safetensors)
  fi
  nohup nice -n 5 .venv/bin/riga train --config "$cfg" --max-steps "$STEPS" --quiet "${args[@]}" \
    >> "runs/$name.log" 2>&1 &
  echo "$name: pid $! (${args[*]})"
}
for run in "${RUNS[@]}"; do
  case $run in
    real-mixed) start real-mixed "$HERE/train-mixed.yaml" ;;
    real-control) start real-control "$HERE/train-synthetic.yaml" ;;
    real-single) start real-single "$HERE/train-single.yaml" ;;
    *) echo "campaign.sh: unknown run $run (real-mixed, real-control or real-single)" >&2; exit 2 ;;
  esac
done
nohup nice -n 10 .venv/bin/python -m riga.training.pool --config "$HERE/train-synthetic.yaml" --workers 1 \
  --first 20 --count "$STEPS" >> runs/pool-filler.log 2>&1 &
echo "pool filler: pid $!"
