"""An independent DAQ in Python: streams real PHM 2009 gearbox records to a geartwin node as
VibrationFrame version 2 (the DAQ's own channel names, a 10-pulse tach on the input shaft, the
load as operating_point.torque_nm) with eclipse-zenoh 1.10.2 (peer mode, multicast scouting
off, explicit endpoint), and collects what the node publishes on geartwin/*/diagnosis and
geartwin/*/alarm.

Usage: daq_v2.py --connect tcp/127.0.0.1:7447 --out seen.json --frames 4 --torque 20
                 ASSET=FILE.csv.gz [ASSET=FILE.csv.gz ...]

Each record (columns input_accel, output_accel, tach; 66 666.667 Hz) is cut into --frames
frames of equal length, published 0.5 s apart. The tach column is a voltage pulse train; its
pulse times are the rising crossings of the midpoint between its low and high levels,
interpolated between samples. After the last frame the script waits for one diagnosis per
asset (or --wait-s) and writes {"diagnosis": {asset: [...]}, "alarm": [...], "errors": [...]}.
"""

import argparse
import csv
import gzip
import json
import sys
import threading
import time

import zenoh

FS_HZ = 66666.667


def read_record(path):
    cols = {"input_accel": [], "output_accel": [], "tach": []}
    with gzip.open(path, "rt") as f:
        for row in csv.DictReader(f):
            for k in cols:
                cols[k].append(float(row[k]))
    return cols


def rising_edges_s(tach):
    lo, hi = min(tach), max(tach)
    mid = 0.5 * (lo + hi)
    out = []
    for k in range(1, len(tach)):
        a, b = tach[k - 1], tach[k]
        if a < mid <= b:
            out.append((k - 1 + (mid - a) / (b - a)) / FS_HZ)
    return out


def peer_config(endpoint):
    """A peer that connects to `endpoint` only: multicast scouting off, no listener."""
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("listen/endpoints", "[]")
    return conf


def frames_of(asset, cols, n_frames, torque, t0_ns):
    n = len(cols["input_accel"])
    per = n // n_frames
    edges = rising_edges_s(cols["tach"])
    for k in range(n_frames):
        a, b = k * per, (k + 1) * per
        start_ns = t0_ns + round(a / FS_HZ * 1e9)
        end_ns = t0_ns + round(b / FS_HZ * 1e9)
        pulses = [t0_ns + round(t * 1e9) for t in edges]
        pulses = [p for p in pulses if start_ns <= p < end_ns]
        yield {
            "schema_version": 2,
            "asset": asset,
            "sequence": k,
            "start_time_ns": start_ns,
            "sample_rate_hz": FS_HZ,
            "channels": [
                {"name": "input_accel", "unit": "V", "samples": cols["input_accel"][a:b]},
                {"name": "output_accel", "unit": "V", "samples": cols["output_accel"][a:b]},
            ],
            "tachs": [{"shaft": "input", "pulses_per_rev": 10, "pulse_times_ns": pulses}],
            "operating_point": {"torque_nm": torque},
        }


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--connect", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--frames", type=int, default=4)
    ap.add_argument("--torque", type=float, default=20.0)
    ap.add_argument("--wait-s", type=float, default=120.0)
    ap.add_argument("records", nargs="+")
    args = ap.parse_args()

    conf = peer_config(args.connect)

    lock = threading.Lock()
    seen = {"diagnosis": {}, "alarm": [], "errors": []}

    def on_diagnosis(sample):
        try:
            d = json.loads(sample.payload.to_bytes())
            with lock:
                seen["diagnosis"].setdefault(d["asset"], []).append(
                    {
                        "verdict": d["verdict"],
                        "suspect": d.get("suspect"),
                        "health_indicator": d.get("health_indicator"),
                        "verdict_reason": d.get("verdict_reason"),
                    }
                )
        except Exception as e:  # noqa: BLE001 - reported, not fatal
            with lock:
                seen["errors"].append(f"diagnosis: {e}")

    def on_alarm(sample):
        try:
            e = json.loads(sample.payload.to_bytes())
            with lock:
                seen["alarm"].append(
                    {k: e.get(k) for k in ("asset", "location", "component_kind", "level", "state")}
                )
        except Exception as e:  # noqa: BLE001
            with lock:
                seen["errors"].append(f"alarm: {e}")

    assets = []
    with zenoh.open(conf) as session:
        subs = [
            session.declare_subscriber("geartwin/*/diagnosis", on_diagnosis),
            session.declare_subscriber("geartwin/*/alarm", on_alarm),
        ]
        time.sleep(1.0)
        for i, spec in enumerate(args.records):
            asset, path = spec.split("=", 1)
            assets.append(asset)
            cols = read_record(path)
            t0_ns = 1_700_000_000_000_000_000 + i * 10_000_000_000
            for frame in frames_of(asset, cols, args.frames, args.torque, t0_ns):
                session.put(
                    f"geartwin/{asset}/vibration",
                    json.dumps(frame),
                    encoding=zenoh.Encoding.APPLICATION_JSON,
                )
                time.sleep(0.5)
        deadline = time.time() + args.wait_s
        while time.time() < deadline:
            with lock:
                if all(a in seen["diagnosis"] for a in assets):
                    break
            time.sleep(0.1)
        time.sleep(1.0)
        for s in subs:
            s.undeclare()
    with lock, open(args.out, "w") as f:
        json.dump(seen, f, indent=1)
    print("done", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
