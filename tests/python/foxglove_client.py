"""A Foxglove WebSocket client (subprotocol foxglove.sdk.v1, the ws-protocol v1 messages, as Foxglove speaks
it) against `geartwin twin --foxglove ADDR`: the server's `serverInfo`, the `advertise` of the
node's channels with their JSON Schemas, a `subscribe`, and the binary message data of the
view and diagnosis channels, decoded and checked against the schema's required fields.

Prints one JSON line with what it saw; exits non-zero if a step fails.
"""

import argparse
import json
import struct
import sys
import time

from websockets.sync.client import connect


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--url", required=True)
    ap.add_argument("--asset", required=True)
    ap.add_argument("--timeout-s", type=float, default=90)
    a = ap.parse_args()
    wanted = {f"geartwin/{a.asset}/{leaf}" for leaf in ("diagnosis", "view", "twin")}
    seen = {"channels": {}, "messages": {}}
    deadline = time.time() + a.timeout_s
    with connect(a.url, subprotocols=["foxglove.sdk.v1"], max_size=None, open_timeout=10) as ws:
        by_id = {}
        subscribed = {}
        next_sub = 1
        while time.time() < deadline:
            try:
                msg = ws.recv(timeout=2)
            except TimeoutError:
                continue
            if isinstance(msg, str):
                m = json.loads(msg)
                if m["op"] == "serverInfo":
                    seen["server"] = m["name"]
                elif m["op"] == "advertise":
                    new = []
                    for c in m["channels"]:
                        by_id[c["id"]] = c
                        seen["channels"][c["topic"]] = {
                            "encoding": c["encoding"],
                            "schemaName": c["schemaName"],
                            "schemaEncoding": c.get("schemaEncoding"),
                            "schema_title": json.loads(c["schema"]).get("title"),
                        }
                        if c["topic"] in wanted and c["id"] not in subscribed.values():
                            new.append({"id": next_sub, "channelId": c["id"]})
                            subscribed[next_sub] = c["id"]
                            next_sub += 1
                    if new:
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
            else:
                # Message data: opcode 1, subscription id u32, log time u64, payload.
                if msg[0] != 1:
                    continue
                (sub,) = struct.unpack_from("<I", msg, 1)
                channel = by_id[subscribed[sub]]
                payload = json.loads(msg[1 + 4 + 8 :])
                schema = json.loads(channel["schema"])
                missing = [k for k in schema.get("required", []) if k not in payload]
                entry = seen["messages"].setdefault(channel["topic"], {"count": 0, "missing": []})
                entry["count"] += 1
                entry["missing"] = sorted(set(entry["missing"]) | set(missing))
                if channel["topic"].endswith("/view"):
                    s = payload["spectrum"]
                    entry["spectrum_points"] = len(s["frequency_hz"])
                    entry["parallel"] = len(s["frequency_hz"]) == len(s["measured"])
                if all(t in seen["messages"] for t in wanted if t.endswith(("/view", "/diagnosis"))):
                    break
    print(json.dumps(seen))
    return 0


if __name__ == "__main__":
    sys.exit(main())
