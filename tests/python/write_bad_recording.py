#!/usr/bin/env python3
"""Writes a copy of a settle recording made wrong in one named way, with the
Python `mcap` writer (not the crate settle records with).

Usage:
    python write_bad_recording.py GOOD.mcap MUTATION OUT.mcap

Mutations:
    plan_path         the scoring plan's signal is not a TOPIC.PORT[INDEX] path
    plan_times        the scoring plan's motion ends before it starts
    plan_band         the scoring plan's settling band is negative
    times_backwards   two consecutive ticks swap their log times on every topic
    ragged_actuators  one tick's actuators group has one element fewer in each port
    ragged_sensors    one tick's sensors group has one element fewer in each port

Everything else (schemas, channels, the other messages, metadata,
attachments) is copied as it is. Exit status 0, or 2 for bad arguments.
"""

from __future__ import annotations

import json
import sys
from typing import Dict, List

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader
from mcap.writer import Writer

MUTATIONS = (
    "plan_path",
    "plan_times",
    "plan_band",
    "times_backwards",
    "ragged_actuators",
    "ragged_sensors",
)


def plan_mutation(plan: Dict, mutation: str) -> Dict:
    if mutation == "plan_path":
        plan["signal"] = "plant.q"
    elif mutation == "plan_times":
        plan["motion_end_s"] = plan["motion_start_s"] - 1.0
    elif mutation == "plan_band":
        plan["settling_band"] = -0.02
    return plan


def shortened(schema, data: bytes, group: str) -> bytes:
    """The tick `data` of `schema` with one element fewer in each port of
    its field `group`."""
    files = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    pool = descriptor_pool.DescriptorPool()
    for file in files.file:
        pool.Add(file)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
    message = cls.FromString(data)
    signals = getattr(message, group)
    for field in signals.DESCRIPTOR.fields:
        values = getattr(signals, field.name)
        if len(values) > 0:
            del values[-1]
    return message.SerializeToString()


def main(argv: List[str]) -> int:
    if len(argv) != 4 or argv[2] not in MUTATIONS:
        print(__doc__, file=sys.stderr)
        return 2
    good, mutation, out = argv[1], argv[2], argv[3]
    with open(good, "rb") as source, open(out, "wb") as sink:
        reader = make_reader(source)
        summary = reader.get_summary()
        writer = Writer(sink)
        writer.start()
        schema_ids = {}
        for sid, schema in summary.schemas.items():
            schema_ids[sid] = writer.register_schema(schema.name, schema.encoding, schema.data)
        channel_ids = {}
        for cid, channel in summary.channels.items():
            channel_ids[cid] = writer.register_channel(
                channel.topic,
                channel.message_encoding,
                schema_ids.get(channel.schema_id, 0),
                dict(channel.metadata),
            )
        for record in reader.iter_metadata():
            metadata = dict(record.metadata)
            if record.name == "scenario":
                metadata["scoring"] = json.dumps(
                    plan_mutation(json.loads(metadata["scoring"]), mutation)
                )
            writer.add_metadata(record.name, metadata)
        for attachment in reader.iter_attachments():
            writer.add_attachment(
                attachment.create_time,
                attachment.log_time,
                attachment.name,
                attachment.media_type,
                attachment.data,
            )
        ticks = sorted(
            {m.log_time for _, c, m in reader.iter_messages() if c.topic == "/tick"}
        )
        swap = {ticks[10]: ticks[11], ticks[11]: ticks[10]}
        ragged_group = {"ragged_actuators": "actuators", "ragged_sensors": "sensors"}
        cut_done = False
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            log_time, data = message.log_time, message.data
            if mutation == "times_backwards":
                log_time = swap.get(log_time, log_time)
            if (
                not cut_done
                and channel.topic == "/tick"
                and mutation in ragged_group
                and log_time == ticks[len(ticks) // 2]
            ):
                data = shortened(schema, data, ragged_group[mutation])
                cut_done = True
            writer.add_message(channel_ids[channel.id], log_time, data, log_time, message.sequence)
        writer.finish()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
