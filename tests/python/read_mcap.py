#!/usr/bin/env python3
"""Reads a geartwin MCAP recording the way a Python client does, with the `mcap` package's
non-seeking reader (`make_reader` over a stream that cannot seek, then `iter_messages`), and
checks every message's JSON against its channel's JSON Schema with the `jsonschema` package.

Usage: read_mcap.py FILE.mcap [--allow-truncated]

Prints one JSON object to stdout:
  messages       messages read
  per_topic      messages per topic
  per_schema     messages per schema name
  metadata       {record name: {key: value}} of the metadata records
  encodings      the distinct [schema encoding, message encoding] pairs
  invalid        one line per message that is not JSON or fails its schema, or whose channel is
                 neither json / jsonschema nor protobuf / protobuf (protobuf frames are counted,
                 not decoded: read_protobuf.py decodes them)
  error          why the stream ended early (a cut or damaged file), or null

Exit status: 0 when every message read validates and the stream ended properly (or, with
--allow-truncated, ended early after what it could read); 1 when a message is invalid; 2 when
the stream ended early without --allow-truncated; 3 when the packages are missing.

Needs: pip install mcap jsonschema
"""

import argparse
import io
import json
import sys

try:
    import jsonschema
    from mcap.reader import make_reader
    from mcap.records import Metadata
    from mcap.stream_reader import StreamReader
except ImportError as e:  # pragma: no cover - depends on the environment
    print(f"read_mcap.py: {e}; pip install mcap jsonschema", file=sys.stderr)
    sys.exit(3)


class NonSeekable(io.RawIOBase):
    """A file seen as a pipe: readable, not seekable, so make_reader picks the non-seeking
    reader that reads front to back like a live stream would."""

    def __init__(self, f):
        self._f = f

    def readable(self):
        return True

    def seekable(self):
        return False

    def readinto(self, b):
        return self._f.readinto(b)


def stream(path):
    # BufferedReader makes read(n) return n bytes unless the file ends.
    return io.BufferedReader(NonSeekable(open(path, "rb")))


def read(path):
    out = {
        "messages": 0,
        "per_topic": {},
        "per_schema": {},
        "metadata": {},
        "encodings": [],
        "invalid": [],
        "error": None,
    }
    validators = {}
    encodings = set()
    reader = make_reader(stream(path), validate_crcs=True)
    assert type(reader).__name__ == "NonSeekingReader", type(reader)
    try:
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            out["messages"] += 1
            out["per_topic"][channel.topic] = out["per_topic"].get(channel.topic, 0) + 1
            name = schema.name if schema is not None else ""
            out["per_schema"][name] = out["per_schema"].get(name, 0) + 1
            encodings.add((schema.encoding if schema else "", channel.message_encoding))
            where = f"{channel.topic} #{message.sequence} at {message.log_time}"
            if schema is not None and (schema.encoding, channel.message_encoding) == ("protobuf", "protobuf"):
                continue
            if schema is None or schema.encoding != "jsonschema" or channel.message_encoding != "json":
                out["invalid"].append(f"{where}: not a json message with a jsonschema schema")
                continue
            if schema.id not in validators:
                s = json.loads(schema.data)
                validators[schema.id] = jsonschema.validators.validator_for(s)(s)
            try:
                validators[schema.id].validate(json.loads(message.data))
            except (ValueError, jsonschema.ValidationError) as e:
                out["invalid"].append(f"{where}: {str(e).splitlines()[0]}")
    except Exception as e:  # a cut or damaged file ends the stream with an exception
        out["error"] = f"{type(e).__name__}: {e}"
    # Metadata records: a second pass over the raw records.
    try:
        for record in StreamReader(stream(path)).records:
            if isinstance(record, Metadata):
                out["metadata"][record.name] = dict(record.metadata)
    except Exception:
        pass  # reported by the first pass already
    out["encodings"] = sorted([list(e) for e in encodings])
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file")
    parser.add_argument("--allow-truncated", action="store_true")
    args = parser.parse_args()
    out = read(args.file)
    print(json.dumps(out, indent=2, sort_keys=True))
    if out["invalid"]:
        return 1
    if out["error"] is not None and not args.allow_truncated:
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
