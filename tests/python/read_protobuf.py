#!/usr/bin/env python3
"""Reads the protobuf vibration frames of a geartwin MCAP recording the way a Python user does,
with `mcap-protobuf-support` (`mcap_protobuf.decoder.DecoderFactory`, which builds the message
class from the FileDescriptorSet in the file's schema record), and compares that descriptor set
with what protoc makes of `schemas/VibrationFrame.proto` (`python -m grpc_tools.protoc`).

Usage: read_protobuf.py FILE.mcap PROTO_FILE

Prints one JSON object to stdout:
  frames       one object per protobuf frame, in file order: topic, asset, sequence,
               schema_version, start_time_ns, sample_rate_hz, channels [{name, unit,
               samples}], tachs [{shaft, pulses_per_rev, pulse_times_ns}] (a version-1
               frame's pinion and wheel trains read as two once-per-revolution trains),
               operating_point {the fields the frame sets} or null
  json_frames  messages on json channels (not decoded here)
  schema       the protobuf schema record's name and encoding, and the channels' message
               encoding
  descriptor   {"recorded": FIELDS, "protoc": FIELDS, "equal": bool}, FIELDS being, per message
               of the file, its fields as [name, number, type, label, type_name, proto3_optional,
               oneof] and its oneofs

Exit status: 0 when the frames decode and the descriptors agree; 1 when they differ; 3 when
the packages are missing.

Needs: pip install mcap mcap-protobuf-support protobuf grpcio-tools
"""

import json
import os
import subprocess
import sys
import tempfile

try:
    from google.protobuf import descriptor_pb2
    from mcap.decoder import DecoderFactory as McapDecoderFactory
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory
    import grpc_tools  # noqa: F401  (protoc is run as a module below)
except ImportError as e:  # pragma: no cover - depends on the environment
    print(
        f"read_protobuf.py: {e}; pip install mcap mcap-protobuf-support protobuf grpcio-tools",
        file=sys.stderr,
    )
    sys.exit(3)


class JsonDecoderFactory(McapDecoderFactory):
    """The JSON frames of a mixed recording (decoded as JSON, then only counted)."""

    def decoder_for(self, message_encoding, schema):
        if message_encoding == "json":
            return json.loads
        return None


def fields(fds_bytes):
    """Per message of the set: the fields (name, number, type, label, type name, proto3
    optional, oneof index) and the oneof names: what a reader relies on."""
    fds = descriptor_pb2.FileDescriptorSet()
    fds.ParseFromString(fds_bytes)
    out = {}
    for f in fds.file:
        for m in f.message_type:
            key = f"{f.package}.{m.name}"
            out[key] = {
                "fields": [
                    [
                        x.name,
                        x.number,
                        descriptor_pb2.FieldDescriptorProto.Type.Name(x.type),
                        descriptor_pb2.FieldDescriptorProto.Label.Name(x.label),
                        x.type_name,
                        x.proto3_optional,
                        x.oneof_index if x.HasField("oneof_index") else None,
                    ]
                    for x in m.field
                ],
                "oneofs": [o.name for o in m.oneof_decl],
                "syntax": f.syntax,
            }
    return out


def protoc_descriptor(proto_path):
    include = os.path.dirname(os.path.abspath(proto_path))
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "set.pb")
        subprocess.run(
            [
                sys.executable,
                "-m",
                "grpc_tools.protoc",
                f"-I{include}",
                f"--descriptor_set_out={out}",
                os.path.abspath(proto_path),
            ],
            check=True,
        )
        with open(out, "rb") as f:
            return f.read()


def tach_trains(frame):
    """The frame's tach trains: version 2's `tachs`, or version 1's `tach` as the pinion's and
    the wheel's once-per-revolution trains (an empty one left out)."""
    trains = [
        {"shaft": t.shaft, "pulses_per_rev": t.pulses_per_rev, "pulse_times_ns": list(t.pulse_times_ns)}
        for t in frame.tachs
    ]
    if frame.HasField("tach"):
        for shaft, pulses in (
            ("pinion", frame.tach.pinion_pulse_times_ns),
            ("wheel", frame.tach.wheel_pulse_times_ns),
        ):
            if pulses:
                trains.append({"shaft": shaft, "pulses_per_rev": 1, "pulse_times_ns": list(pulses)})
    return trains


def main():
    path, proto = sys.argv[1], sys.argv[2]
    out = {"frames": [], "json_frames": 0, "schema": None, "descriptor": None}
    recorded = None
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory(), JsonDecoderFactory()])
        for schema, channel, message, frame in reader.iter_decoded_messages(
            log_time_order=False
        ):
            if channel.message_encoding != "protobuf":
                out["json_frames"] += 1
                continue
            recorded = schema.data
            out["schema"] = {
                "name": schema.name,
                "encoding": schema.encoding,
                "message_encoding": channel.message_encoding,
            }
            out["frames"].append(
                {
                    "topic": channel.topic,
                    "log_time": message.log_time,
                    "asset": frame.asset,
                    "schema_version": frame.schema_version,
                    "sequence": frame.sequence,
                    "start_time_ns": frame.start_time_ns,
                    "sample_rate_hz": frame.sample_rate_hz,
                    "channels": [
                        {"name": c.name, "unit": c.unit, "samples": list(c.samples)}
                        for c in frame.channels
                    ],
                    "tachs": tach_trains(frame),
                    "operating_point": (
                        {
                            f.name: value
                            for f, value in frame.operating_point.ListFields()
                        }
                        if frame.HasField("operating_point")
                        else None
                    ),
                }
            )
    if recorded is None:
        print(json.dumps(out))
        print("read_protobuf.py: no protobuf frame in the file", file=sys.stderr)
        return 1
    mine, theirs = fields(recorded), fields(protoc_descriptor(proto))
    out["descriptor"] = {"recorded": mine, "protoc": theirs, "equal": mine == theirs}
    print(json.dumps(out))
    return 0 if mine == theirs else 1


if __name__ == "__main__":
    sys.exit(main())
