#!/usr/bin/env bash
# The GPU check, in under 10 minutes on one CUDA GPU: the planner bench at 20x20 and a
# 20x20 `mcts` run, both with device=cuda, their figures written under one folder.
#
#   bash bench/gpu.sh [FIGURES_DIR]        # default: gpu-figures/
#   DEVICE=cpu bash bench/gpu.sh /tmp/f    # the same steps on the CPU (a smoke run of the script)
#
# Run it from the repository's root with the package importable and a CUDA build of torch
# (docs/index.md, "On a GPU"). It writes machine.txt (nvidia-smi and the machine line),
# planner.txt (bench/planner.py's table), mcts_greedy_20/ (the run's results.json and
# train.log) and figures.txt, the figures the docs quote.
set -uo pipefail
out="${1:-gpu-figures}"
device="${DEVICE:-cuda}"
mkdir -p "$out"
export PYTHONUNBUFFERED=1 PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"

{ nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv 2>&1 || true
  python -c "from adhoc_torchrl.machine import machine_line; print(machine_line('$device'))"; } > "$out/machine.txt"
cat "$out/machine.txt"

# the learned b100 search against its network floor, torch path and fused path side by side
timeout 330 python bench/planner.py --device "$device" --sizes 20 --oracle-states 0 --b1-states 5 2>&1 \
  | tee "$out/planner.txt"
planner_status=${PIPESTATUS[0]}

# a short protocol run: 10 training episodes (their planned steps are single-state searches),
# then one evaluation of 100 episodes as one batch
rm -rf "$out/mcts_greedy_20"
timeout 210 python train.py agent=mcts team=greedy world=20 device="$device" "train.evaluate_after=[10]" \
  eval.episodes=100 logger.tensorboard=false hydra.run.dir="$out/mcts_greedy_20" 2>&1 | tee "$out/train.txt"
train_status=${PIPESTATUS[0]}

python - "$out" "$planner_status" "$train_status" <<'EOF' | tee "$out/figures.txt"
import json, sys
from pathlib import Path
out, planner_status, train_status = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
print((out / "machine.txt").read_text().strip())
print(f"planner bench: exit {planner_status}" + (" (timed out)" if planner_status == 124 else ""))
for line in (out / "planner.txt").read_text().splitlines():
    if line.startswith(("N |", "20 |", "N = ")):
        print("  " + line)
print(f"mcts greedy 20x20 run: exit {train_status}" + (" (timed out)" if train_status == 124 else ""))
results = out / "mcts_greedy_20" / "results.json"
if results.exists():
    for e in json.loads(results.read_text())["evaluations"]:
        print(f"  after {e['after_episodes']}: {e['mean']:.2f} steps [{e['low']:.2f}, {e['high']:.2f}], "
              f"{e['capped']} capped, evaluation {e['seconds']:.0f} s "
              f"({1e3 * e['seconds'] / max(max(e['steps']), 1):.0f} ms per batched step)")
EOF
exit $(( planner_status != 0 || train_status != 0 ))
