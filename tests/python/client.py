"""A monitoring client in Python: subscribes to a geartwin node's diagnosis and alarm keys with
eclipse-zenoh 1.10.2 (peer mode, multicast scouting off, explicit endpoint), decodes every
payload as JSON, checks the encoding names the schema, and writes what it saw as JSON.

Usage: client.py --connect tcp/127.0.0.1:7447 --seconds 60 --out seen.json [--prefix geartwin]
It prints `ready` once subscribed and exits after --seconds or once --until-file exists.
"""

import argparse
import json
import os
import sys
import threading
import time

import zenoh


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--connect", required=True)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--out", required=True)
    ap.add_argument("--prefix", default="geartwin")
    ap.add_argument("--until-file", default=None)
    args = ap.parse_args()

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("connect/endpoints", json.dumps([args.connect]))
    conf.insert_json5("listen/endpoints", "[]")

    lock = threading.Lock()
    seen = {"diagnosis": {}, "alarm": {}, "errors": [], "alarm_events": []}

    def on_sample(kind: str):
        def handler(sample: zenoh.Sample) -> None:
            key = str(sample.key_expr)
            asset = key.split("/")[1]
            try:
                value = json.loads(sample.payload.to_bytes())
                encoding = str(sample.encoding)
                expected = "Diagnosis" if kind == "diagnosis" else "AlarmEvent"
                if "application/json" not in encoding or expected not in encoding:
                    raise ValueError(f"encoding {encoding!r} does not name {expected}")
                if value.get("asset") != asset:
                    raise ValueError(f"asset {value.get('asset')!r} on key {key}")
                with lock:
                    seen[kind][asset] = seen[kind].get(asset, 0) + 1
                    if kind == "alarm":
                        seen["alarm_events"].append(
                            {k: value[k] for k in ("asset", "location", "level", "state", "severity", "time_ns")}
                        )
            except Exception as e:  # noqa: BLE001 - every failure is reported, none is fatal
                with lock:
                    seen["errors"].append(f"{key}: {e}")
        return handler

    with zenoh.open(conf) as session:
        subs = [
            session.declare_subscriber(f"{args.prefix}/*/diagnosis", on_sample("diagnosis")),
            session.declare_subscriber(f"{args.prefix}/*/alarm", on_sample("alarm")),
        ]
        print("ready", flush=True)
        deadline = time.time() + args.seconds
        while time.time() < deadline:
            if args.until_file and os.path.exists(args.until_file):
                break
            time.sleep(0.05)
        time.sleep(0.5)
        for s in subs:
            s.undeclare()
    with lock, open(args.out, "w") as f:
        json.dump(seen, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
