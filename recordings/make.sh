#!/usr/bin/env bash
# Re-makes the recordings of this folder with the rig and the twin node as separate processes
# over loopback Zenoh: for each scenario a node records to <scenario>.mcap while a rig publishes
# 30 s of frames at 5× real time (ADC steps of 0.01 m/s²; the defect appears at 5 s); the node is then stopped with SIGTERM (which finishes the file).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
bin=target/release/geartwin
endpoint=tcp/127.0.0.1:17447
cache=${GEARTWIN_CACHE:-$HOME/.cache/geartwin/signatures}
record() { # name, rig arguments... (the node monitors $channels, the rig sends them)
  local name=$1; shift
  rm -f "recordings/$name.mcap"
  $bin twin --listen $endpoint --record "recordings/$name.mcap" --hop-s 5 --node rec --wait-for-banks \
    --cache "$cache" --channels "${channels:-1}" > /dev/null &
  local twin=$!
  sleep 1
  $bin rig --connect $endpoint --asset "$name" --duration 30s --rate 5 --seed 42 --resolution-digits 2 \
    --channels "${channels:-1}" "$@"
  sleep 3
  kill -TERM $twin
  wait $twin
}
record healthy
record wheel40 --defect wheel:0.4@5s
record pinion40 --defect pinion:0.4@5s
record pinion60 --defect pinion:0.6@5s
# A two-channel asset: the pinion-housing x and the wheel-housing y accelerometers.
channels=acc_pinion_x_mps2,acc_wheel_y_mps2 record pinion40-2ch --defect pinion:0.4@5s
ls -l recordings/*.mcap
