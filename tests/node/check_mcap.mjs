// Reads MCAP files recorded by settle with the MCAP ecosystem's TypeScript
// reader, as Foxglove and Lichtblick do.
//
// Usage: node check_mcap.mjs FILE...
//
// Each file is opened with @mcap/core's McapIndexedReader (through its
// summary, chunk indexes and message indexes). Every protobuf message is
// decoded with protobufjs as the message its schema's FileDescriptorSet
// describes, and must use no field number the schema does not declare;
// every JSON message must parse. The messages read per channel must equal
// the counts in the file's statistics. Then the indexes are used as a
// viewer uses them: the messages of one topic alone, and those of a window
// in the middle of the run, must be exactly the ones a full read finds
// there.
//
// Prints one JSON object per file on its own line:
//   {"file", "messages", "topics": {topic: count}, "topic_read": {topic, count},
//    "window": {start_ns, end_ns, count}, "errors": [str, ...]}
// Exit status: 0 when no file has errors, 1 otherwise.

import { open } from "node:fs/promises";

import { McapIndexedReader } from "@mcap/core";
import { decompress } from "fzstd";
import protobuf from "protobufjs";
import "protobufjs/ext/descriptor/index.js";

import { readable } from "./readable.mjs";

const MAX_ERRORS = 20;

/** The field numbers a protobuf reader finds at the top level of `data`. */
function fieldNumbers(data) {
  const reader = protobuf.Reader.create(data);
  const numbers = new Set();
  while (reader.pos < reader.len) {
    const tag = reader.uint32();
    numbers.add(tag >>> 3);
    reader.skipType(tag & 7);
  }
  return numbers;
}

/** A decoder of one channel's messages: returns an error or null. */
function decoderOf(channel, schema) {
  if (channel.messageEncoding === "json") {
    return (data) => {
      try {
        JSON.parse(new TextDecoder().decode(data));
        return null;
      } catch (e) {
        return `not JSON: ${e.message}`;
      }
    };
  }
  if (channel.messageEncoding !== "protobuf" || schema?.encoding !== "protobuf") {
    throw new Error(`${channel.topic}: encoding ${channel.messageEncoding} is not checked`);
  }
  const type = protobuf.Root.fromDescriptor(schema.data).lookupType(schema.name);
  const declared = new Set(type.fieldsArray.map((f) => f.id));
  return (data) => {
    try {
      type.decode(data);
    } catch (e) {
      return `does not decode as ${schema.name}: ${e.message}`;
    }
    for (const number of fieldNumbers(data)) {
      if (!declared.has(number)) {
        return `field ${number} is not in ${schema.name}`;
      }
    }
    return null;
  };
}

async function check(file) {
  const errors = [];
  const error = (text) => errors.length < MAX_ERRORS && errors.push(text);
  let handle;
  try {
    handle = await open(file, "r");
    const { size } = await handle.stat();
    const reader = await McapIndexedReader.Initialize({
      readable: readable(handle, size),
      decompressHandlers: { zstd: (data, size) => decompress(data, new Uint8Array(Number(size))) },
    });
    const decoders = new Map();
    for (const channel of reader.channelsById.values()) {
      decoders.set(channel.id, decoderOf(channel, reader.schemasById.get(channel.schemaId)));
    }
    const counts = new Map();
    const times = [];
    let messages = 0;
    for await (const message of reader.readMessages()) {
      messages += 1;
      times.push(message.logTime);
      counts.set(message.channelId, (counts.get(message.channelId) ?? 0) + 1);
      const problem = decoders.get(message.channelId)(message.data);
      if (problem) {
        const topic = reader.channelsById.get(message.channelId).topic;
        error(`${topic} at ${message.logTime} ns: ${problem}`);
      }
    }
    const stats = reader.statistics;
    if (!stats) {
      error("no statistics");
    } else {
      if (stats.messageCount !== BigInt(messages)) {
        error(`statistics count ${stats.messageCount} messages, read ${messages}`);
      }
      for (const [id, channel] of reader.channelsById) {
        const stated = stats.channelMessageCounts.get(id) ?? 0n;
        if (stated !== BigInt(counts.get(id) ?? 0)) {
          error(`${channel.topic}: statistics count ${stated}, read ${counts.get(id) ?? 0}`);
        }
      }
    }
    const topics = {};
    for (const [id, channel] of reader.channelsById) {
      topics[channel.topic] = counts.get(id) ?? 0;
    }

    // One topic alone, through the message indexes.
    const topic = "/tick";
    let topicCount = 0;
    for await (const message of reader.readMessages({ topics: [topic] })) {
      topicCount += 1;
      if (reader.channelsById.get(message.channelId).topic !== topic) {
        error(`a read of ${topic} gave a message of another topic`);
      }
    }
    if (topicCount !== (topics[topic] ?? 0)) {
      error(`a read of ${topic} alone gave ${topicCount} messages, a full read ${topics[topic]}`);
    }

    // A window in the middle of the run.
    const first = times.reduce((a, b) => (b < a ? b : a), times[0] ?? 0n);
    const last = times.reduce((a, b) => (b > a ? b : a), times[0] ?? 0n);
    const start = first + (last - first) / 2n;
    const end = start + (last - first) / 10n;
    const expected = times.filter((t) => t >= start && t <= end).length;
    let windowCount = 0;
    for await (const message of reader.readMessages({ startTime: start, endTime: end })) {
      windowCount += 1;
      if (message.logTime < start || message.logTime > end) {
        error(`a read of [${start}, ${end}] ns gave a message at ${message.logTime} ns`);
      }
    }
    if (windowCount !== expected) {
      error(`a read of [${start}, ${end}] ns gave ${windowCount} messages, a full read ${expected}`);
    }
    return {
      file,
      messages,
      topics,
      topic_read: { topic, count: topicCount },
      window: { start_ns: String(start), end_ns: String(end), count: windowCount },
      errors,
    };
  } catch (e) {
    return { file, errors: [`not readable: ${e.message}`] };
  } finally {
    await handle?.close();
  }
}

let failed = false;
for (const file of process.argv.slice(2)) {
  const report = await check(file);
  failed ||= report.errors.length > 0;
  console.log(JSON.stringify(report));
}
process.exitCode = failed ? 1 : 0;
