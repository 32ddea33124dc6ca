#!/usr/bin/env bash
# Leave-one-run-out through the live node: each shared PHM run streamed by the Python DAQ into
# `geartwin twin --assets`, against a baseline of the other healthy runs of its gearbox.
# Usage: docs/bench/loo_node.sh (after `cargo build --release`; needs eclipse-zenoh 1.10 for
# Python and the shared PHM 2009 records beside the repository or in $GEARTWIN_DATA_DIR).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
B=${GEARTWIN:-$ROOT/target/release/geartwin}
D=${GEARTWIN_DATA_DIR:-$(cd "$(dirname "$0")/../../.." && pwd)/shared/data}/phm09-gearbox
W=${TMPDIR:-/tmp}/geartwin-loo-node; rm -rf $W; mkdir -p $W; cd $W
declare -A HEALTHY=([helical]="helical1_30hz_High_1 helical1_30hz_High_2 helical1_40hz_High_1 helical1_50hz_High_1" [spur]="spur1_30hz_High_1 spur1_30hz_High_2 spur1_40hz_High_1 spur1_50hz_High_1")
declare -A FAULTY=([helical]="helical2_30hz_High_1 helical5_30hz_High_1" [spur]="spur2_30hz_High_1")
: > assets.toml; RECS=()
for g in helical spur; do
  for r in ${HEALTHY[$g]} ${FAULTY[$g]}; do
    train=(); for h in ${HEALTHY[$g]}; do [ "$h" != "$r" ] && train+=("$D/$h.csv.gz"); done
    loads=$(printf '20,%.0s' "${train[@]}"); loads=${loads%,}
    $B baseline learn "${train[@]}" --load-nm $loads --gearbox $ROOT/gearboxes/phm09-$g.toml --fs 66666.667 --column input_accel --column output_accel --tach-column tach --out $r.json > /dev/null 2>&1
    a=$(echo $r | tr -d '_' | cut -c1-40)
    printf '[[asset]]\nname = "%s"\ngearbox = "%s/gearboxes/phm09-%s.toml"\nchannels = ["input_accel", "output_accel"]\nbaseline = "%s.json"\nwindow_s = 3.99\nhop_s = 3.99\nalarm = { persistence_k = 1, persistence_n = 1 }\n\n' $a "$ROOT" $g $r >> assets.toml
    RECS+=("$a=$D/$r.csv.gz")
  done
done
$B twin --assets assets.toml --listen tcp/127.0.0.1:7461 --record run.mcap --duration 120s > twin.out 2> twin.err &
TW=$!; sleep 3
python3 $ROOT/tests/python/daq_v2.py --connect tcp/127.0.0.1:7461 --out seen.json "${RECS[@]}" > /dev/null
kill -TERM $TW; wait $TW || true
D=$D python3 - <<'PY'
import json, os
s=json.load(open('seen.json')); L={l['file'].replace('.csv.gz','').replace('_',''):l for l in json.load(open(os.environ['D'] + '/labels.json'))}
print("| run | truth | verdict | HI | suspect | damage alarms raised |"); print("|---|---|---|---|---|---|")
for a,d in s['diagnosis'].items():
    x=d[0]; al=sorted({f"{e['location']} ({e['level']})" for e in s['alarm'] if e['asset']==a and e['state']=='unacknowledged' and e['location']!='sensor'})
    hi=x['health_indicator']; print(f"| {L[a]['file'].replace('.csv.gz','')} | {L[a]['faults']} | {x['verdict']} | {'' if hi is None else f'{hi:.2f}'} | {(x['suspect'] or {}).get('gear') or (x['suspect'] or {}).get('bearing') or '—'} | {', '.join(al) or '—'} |")
PY
$B inspect run.mcap --json | python3 -c "import json,sys; print('frames recorded:', json.load(sys.stdin)['per_schema']['VibrationFrame'])"
