"""An independent client in Python (eclipse-zenoh 1.10.2, peer, multicast scouting off,
explicit endpoint) of a drivetrain asset's online commissioning: streams real PHM 2009 records
as VibrationFrame v2 (frames as daq_v2.py cuts them; each record a new stream whose sequence
starts at 0), waits for the diagnoses, queries geartwin/<asset>/commission, optionally sends a
command on geartwin/<asset>/commission/command and queries again.

Usage: commission_client.py --connect tcp/127.0.0.1:7447 --out seen.json --asset c30
           [--expect-diagnoses 4] [--command finish] [FILE.csv.gz ...]

Writes {"diagnosis": [...], "before": [replies], "after": [replies], "errors": [...]}.
"""

import argparse
import json
import os
import sys
import threading
import time

import zenoh

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from daq_v2 import frames_of, peer_config, read_record  # noqa: E402


def query(session, key):
    out = []
    for reply in session.get(key, timeout=10.0):
        if reply.ok is not None:
            out.append(json.loads(reply.ok.payload.to_bytes()))
        else:
            out.append({"error": reply.err.payload.to_string()})
    return out


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--connect", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--asset", required=True)
    ap.add_argument("--expect-diagnoses", type=int, default=0)
    ap.add_argument("--command")
    ap.add_argument("--wait-s", type=float, default=120.0)
    ap.add_argument("records", nargs="*")
    args = ap.parse_args()

    conf = peer_config(args.connect)

    lock = threading.Lock()
    seen = {"diagnosis": [], "before": [], "after": [], "errors": []}

    def on_diagnosis(sample):
        try:
            d = json.loads(sample.payload.to_bytes())
            with lock:
                seen["diagnosis"].append(
                    {"verdict": d["verdict"], "verdict_reason": d.get("verdict_reason")}
                )
        except Exception as e:  # noqa: BLE001 - reported, not fatal
            with lock:
                seen["errors"].append(f"diagnosis: {e}")

    key = f"geartwin/{args.asset}"
    with zenoh.open(conf) as session:
        sub = session.declare_subscriber(f"{key}/diagnosis", on_diagnosis)
        time.sleep(1.0)
        for i, path in enumerate(args.records):
            cols = read_record(path)
            # Hours apart: separate periods by time as well as by the stream restart.
            t0_ns = 1_700_000_000_000_000_000 + i * 3_600_000_000_000
            for frame in frames_of(args.asset, cols, 4, 20.0, t0_ns):
                session.put(
                    f"{key}/vibration",
                    json.dumps(frame),
                    encoding=zenoh.Encoding.APPLICATION_JSON,
                )
                time.sleep(0.3)
        deadline = time.time() + args.wait_s
        while time.time() < deadline:
            with lock:
                if len(seen["diagnosis"]) >= args.expect_diagnoses:
                    break
            time.sleep(0.1)
        time.sleep(0.5)
        seen["before"] = query(session, f"{key}/commission")
        if args.command:
            command = {"asset": args.asset, "user": "python", "command": args.command}
            session.put(
                f"{key}/commission/command",
                json.dumps(command),
                encoding=zenoh.Encoding.APPLICATION_JSON,
            )
            deadline = time.time() + 10.0
            while time.time() < deadline:
                time.sleep(0.2)
                seen["after"] = query(session, f"{key}/commission")
                if seen["after"] and seen["after"][0].get("phase") != seen["before"][0].get(
                    "phase"
                ):
                    break
        sub.undeclare()
    with lock, open(args.out, "w") as f:
        json.dump(seen, f, indent=1)
    print("done", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
