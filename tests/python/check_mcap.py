#!/usr/bin/env python3
"""Check an MCAP file written by eft-lab's `mcap_out` with the `mcap` Python package.

Usage: check_mcap.py FILE.mcap [--expect TOPIC=COUNT ...]

Opens FILE with `mcap.reader.make_reader`, iterates every message, decodes each CDR
payload with `struct.unpack_from` using the field list this script flattens from the
channel's ros2msg schema text (the top-level definition, then each nested one after a
`====` line and `MSG: name`; fixed arrays `Type[N] name` without a length prefix), and
checks:

* schema `eft/msg/Runs`, encoding `ros2msg`, message encoding `cdr`, CDR_LE header
  `00 01 00 00`, payload length 4 + size n, every field `float32` or `float64` (one type
  per file, the `precision` of `eft.output`);
* the topics are `/runs`, `/runs_2`, ...; each channel's `variants` metadata (a JSON list)
  names its runs, whose fields (the channel's `fields` metadata) are the schema's top-level
  fields in that order; every `eft.config` variant is on exactly one topic;
* `log_time` strictly increases on each topic, `publish_time == log_time`, and (when the
  `eft.output` metadata gives the decimation K) the sequence of the k-th message is k K;
* every value is finite;
* the `eft.record`, `eft.config` and `eft.summary` metadata records are present, one
  config and one summary per variant, the summary JSON parses;
* `--expect TOPIC=COUNT` counts, if given.

Prints one JSON line `{topic: count}` and exits 0; on any failure prints the reasons to
stderr and exits 1 (2 for bad usage or a file that cannot be opened).
"""

import argparse
import json
import math
import re
import struct
import sys
from collections import defaultdict

from mcap.reader import make_reader

TOPIC_RE = re.compile(r"^/runs(_[1-9][0-9]*)?$")
SCHEMA = "eft/msg/Runs"
FLOATS = {"float32": ("f", 4, "f32"), "float64": ("d", 8, "f64")}
ARRAY_RE = re.compile(r"^(?P<type>[\w/]+)\[(?P<n>\d+)\]$")


def definitions(text):
    """The definitions of a ros2msg schema: {name or None for the top level: [(type, field)]}."""
    defs = {}
    current = None
    defs[current] = []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if re.fullmatch(r"=+", line):
            current = "pending"
            continue
        if current == "pending":
            if not line.startswith("MSG: "):
                raise ValueError(f"a separator not followed by 'MSG: name' but {raw!r}")
            current = line[5:].strip()
            defs[current] = []
            continue
        parts = line.split()
        if len(parts) != 2:
            raise ValueError(f"unsupported schema line {raw!r} (expected 'type name')")
        defs[current].append((parts[0], parts[1]))
    return defs


def flatten(defs, name=None, prefix=""):
    """[(path, float type)] of definition `name`, arrays expanded in order."""
    out = []
    for typ, field in defs[name]:
        if typ in FLOATS:
            out.append((prefix + field, typ))
            continue
        if typ in defs:
            out.extend(flatten(defs, typ, f"{prefix}{field}."))
            continue
        m = ARRAY_RE.match(typ)
        if not m or m.group("type") not in defs:
            raise ValueError(f"field {field!r} has type {typ!r}: not a float nor a fixed array of a nested definition")
        for i in range(int(m.group("n"))):
            out.extend(flatten(defs, m.group("type"), f"{prefix}{field}[{i}]."))
    if not out:
        raise ValueError(f"definition {name or 'top'!r} has no fields")
    return out


def parse_fields(text):
    """(field paths, struct code, value size, precision name, top-level field names) of an
    eft runs schema."""
    defs = definitions(text)
    fields = flatten(defs)
    types = {t for _, t in fields}
    if len(types) != 1:
        raise ValueError(f"mixed float types {sorted(types)}")
    code, size, name = FLOATS[types.pop()]
    return [p for p, _ in fields], code, size, name, [f for _, f in defs[None]]


class Checker:
    """Accumulates counts and failures while reading one file."""

    def __init__(self):
        self.errors = []
        self.counts = defaultdict(int)
        self.last_time = {}
        self.fields_of = {}  # schema id -> field list, or None if unusable
        self.variants = {}  # topic -> its runs' variant names
        self.meta = defaultdict(list)
        self.summary = None

    def fail(self, msg):
        if len(self.errors) < 50:
            self.errors.append(msg)

    def read(self, f):
        reader = make_reader(f)
        self.summary = reader.get_summary()
        if self.summary is None:
            self.fail("no summary section")
        for m in reader.iter_metadata():
            self.meta[m.name].append(dict(m.metadata))
        output = self.meta.get("eft.output", [{}])[0]
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            self.message(schema, channel, message, output)

    def schema_fields(self, schema, channel):
        topic = channel.topic
        if schema.id in self.fields_of:
            return self.fields_of[schema.id]
        if schema.encoding != "ros2msg":
            self.fail(f"{topic}: schema encoding {schema.encoding!r}, want 'ros2msg'")
        try:
            fields = parse_fields(schema.data.decode("utf-8"))
        except (ValueError, UnicodeDecodeError) as e:
            self.fail(f"{topic}: schema {schema.name!r}: {e}")
            fields = None
        if not TOPIC_RE.match(topic):
            self.fail(f"unexpected topic {topic!r}")
        if schema.name != SCHEMA:
            self.fail(f"{topic}: schema {schema.name!r}, want {SCHEMA!r}")
        try:
            variants = json.loads(channel.metadata.get("variants", ""))
            names = json.loads(channel.metadata.get("fields", ""))
        except ValueError as e:
            self.fail(f"{topic}: variants or fields metadata is not JSON: {e}")
            variants, names = [], []
        if fields is not None and names != fields[4]:
            self.fail(f"{topic}: fields metadata {names}, schema's top-level fields {fields[4]}")
        if len(variants) != len(names) or len(set(variants)) != len(variants):
            self.fail(f"{topic}: variants {variants} do not name its {len(names)} fields once each")
        self.variants[topic] = variants
        self.fields_of[schema.id] = fields
        return fields

    def message(self, schema, channel, message, output):
        topic = channel.topic
        k = self.counts[topic]
        self.counts[topic] += 1
        if schema is None:
            self.fail(f"{topic}: no schema")
            return
        parsed = self.schema_fields(schema, channel)
        if parsed is None:
            return
        fields, code, size, precision, _ = parsed
        if output.get("precision", precision) != precision:
            self.fail(f"{topic}: schema is {precision}, eft.output says {output['precision']}")
        if channel.message_encoding != "cdr":
            self.fail(f"{topic}: message encoding {channel.message_encoding!r}, want 'cdr'")
        data = message.data
        n = len(fields)
        if data[:4] != b"\x00\x01\x00\x00":
            self.fail(f"{topic}[{k}]: CDR header {bytes(data[:4]).hex()}, want 00010000")
        if len(data) != 4 + size * n:
            self.fail(f"{topic}[{k}]: payload {len(data)} bytes, want {4 + size * n}")
            return
        values = struct.unpack_from("<" + code * n, data, 4)
        for name, v in zip(fields, values):
            if not math.isfinite(v):
                self.fail(f"{topic}[{k}].{name} = {v}")
        t = message.log_time
        if topic in self.last_time and t <= self.last_time[topic]:
            self.fail(f"{topic}[{k}]: log_time {t} not after {self.last_time[topic]}")
        self.last_time[topic] = t
        if message.publish_time != t:
            self.fail(f"{topic}[{k}]: publish_time {message.publish_time} != log_time {t}")
        decimate = int(output["decimate"]) if "decimate" in output else None
        if decimate is not None and message.sequence != (k * decimate) % 2**32:
            self.fail(f"{topic}[{k}]: sequence {message.sequence}, want {k * decimate}")

    def finish(self, expect):
        counts = self.counts
        named = [v for t in sorted(self.variants) for v in self.variants[t]]
        per_variant = set(named)
        if len(named) != len(per_variant):
            self.fail(f"a variant is on two topics: {named}")
        if not per_variant:
            self.fail("no variant topics")
        if self.summary is not None and self.summary.statistics is not None:
            for cid, c in self.summary.statistics.channel_message_counts.items():
                topic = self.summary.channels[cid].topic
                if counts.get(topic, 0) != c:
                    self.fail(f"{topic}: read {counts.get(topic, 0)} messages, statistics say {c}")

        records = self.meta.get("eft.record", [])
        if len(records) != 1:
            self.fail(f"want one eft.record metadata record, got {len(records)}")
        for name, key in (("eft.config", "toml"), ("eft.summary", "json")):
            got = {m.get("variant"): m for m in self.meta.get(name, [])}
            if set(got) != set(per_variant):
                self.fail(f"{name} variants {sorted(map(str, got))}, topics {sorted(per_variant)}")
            for variant, m in got.items():
                if not m.get(key):
                    self.fail(f"{name} {variant!r}: no {key!r}")
                elif key == "json":
                    try:
                        s = json.loads(m[key])
                    except ValueError as e:
                        self.fail(f"{name} {variant!r}: JSON does not parse: {e}")
                        continue
                    if s.get("variant") != variant:
                        self.fail(f"{name} {variant!r}: JSON variant {s.get('variant')!r}")

        for topic, want in expect.items():
            if counts.get(topic, 0) != want:
                self.fail(f"{topic}: {counts.get(topic, 0)} messages, expected {want}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("path")
    ap.add_argument("--expect", action="append", default=[], metavar="TOPIC=COUNT")
    args = ap.parse_args(argv)
    expect = {}
    for e in args.expect:
        topic, sep, count = e.rpartition("=")
        if not sep or not count.isdigit():
            ap.error(f"--expect {e!r}: want TOPIC=COUNT")
        expect[topic] = int(count)

    try:
        f = open(args.path, "rb")
    except OSError as e:
        print(f"check_mcap: {args.path}: {e}", file=sys.stderr)
        return 2
    c = Checker()
    try:
        with f:
            c.read(f)
    except Exception as e:  # a damaged file is a failure to report, not a traceback
        c.fail(f"reading {args.path}: {type(e).__name__}: {e}")
    c.finish(expect)
    if c.errors:
        for e in c.errors:
            print(f"check_mcap: {e}", file=sys.stderr)
        return 1
    print(json.dumps(dict(sorted(c.counts.items()))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
