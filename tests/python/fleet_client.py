"""A monitoring system that connects late to a geartwin fleet, in Python (eclipse-zenoh 1.10.2,
client mode through the site's router, multicast scouting off).

Without waiting for any change it gets the current alarm state of every asset twice: from the
owners' status queryables (`geartwin/*/status`) and from the retained states every node keeps
(`geartwin/*/state`). Then it listens to diagnoses and alarm events for --seconds and notes the
node that produced each. Prints one JSON object:
{"status": {asset: {"node", "epoch", "alarms": {"loc/level": state}}},
 "state": {asset: {"node", "epoch", "alarms": {"loc/level": own}}},
 "diagnosis_nodes": {asset: [nodes]}, "alarm_events": n, "errors": [...]}

Usage: fleet_client.py --connect tcp/127.0.0.1:7447 [--seconds 5]
"""

import argparse
import json
import threading
import time

import zenoh


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--connect", required=True)
    ap.add_argument("--seconds", type=float, default=5.0)
    args = ap.parse_args()
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("connect/endpoints", json.dumps([args.connect]))
    out = {"status": {}, "state": {}, "diagnosis_nodes": {}, "alarm_events": 0, "errors": []}
    lock = threading.Lock()
    with zenoh.open(conf) as session:
        for reply in session.get("geartwin/*/status", timeout=5.0):
            if not reply.ok:
                out["errors"].append(f"status error reply: {reply.err.payload.to_string()}")
                continue
            status = json.loads(reply.ok.payload.to_bytes())
            for a in status["assets"]:
                out["status"][a["asset"]] = {
                    "node": status["node"],
                    "epoch": a.get("ownership_epoch"),
                    "alarms": {f"{x['location']}/{x['level']}": x["state"] for x in a["alarms"]},
                }
        for reply in session.get("geartwin/*/state", timeout=5.0):
            if not reply.ok:
                continue
            s = json.loads(reply.ok.payload.to_bytes())
            if "AssetState" not in str(reply.ok.encoding):
                out["errors"].append(f"state encoding {reply.ok.encoding}")
            best = out["state"].get(s["asset"])
            if best is None or (s["epoch"], s["saved_ns"]) > (best["epoch"], best["saved_ns"]):
                out["state"][s["asset"]] = {
                    "node": s["node"],
                    "epoch": s["epoch"],
                    "saved_ns": s["saved_ns"],
                    "alarms": {f"{x['location']}/{x['level']}": x["own"] for x in s["alarms"]},
                }

        def on_diagnosis(sample: zenoh.Sample) -> None:
            d = json.loads(sample.payload.to_bytes())
            with lock:
                nodes = out["diagnosis_nodes"].setdefault(d["asset"], [])
                if d.get("node") not in nodes:
                    nodes.append(d.get("node"))

        def on_alarm(sample: zenoh.Sample) -> None:
            e = json.loads(sample.payload.to_bytes())
            with lock:
                out["alarm_events"] += 1
                if not e.get("node"):
                    out["errors"].append(f"alarm event without node: {e}")

        subs = [
            session.declare_subscriber("geartwin/*/diagnosis", on_diagnosis),
            session.declare_subscriber("geartwin/*/alarm", on_alarm),
        ]
        time.sleep(args.seconds)
        for s in subs:
            s.undeclare()
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
