// Times @mcap/core's McapIndexedReader on one recording as a viewer uses
// it: opening the file (summary and chunk indexes), reading a window of
// time, reading one topic alone, and another topic within the window.
//
// Usage: node seek_times.mjs FILE START_NS END_NS TOPIC WINDOW_TOPIC
//
// Each read is made REPEATS times on a freshly opened reader and the
// fastest is kept. Prints one JSON object:
//   {"file", "open_ms", "window": {"count", "ms"}, "topic": {"topic", "count", "ms"},
//    "topic_window": {"topic", "count", "ms"}}

import { open } from "node:fs/promises";

import { McapIndexedReader } from "@mcap/core";
import { decompress } from "fzstd";

import { readable } from "./readable.mjs";

const REPEATS = 3;

/** A reader of `file` freshly opened, and the milliseconds that took. */
async function opened(file) {
  const handle = await open(file, "r");
  const { size } = await handle.stat();
  const start = performance.now();
  const reader = await McapIndexedReader.Initialize({
    readable: readable(handle, size),
    decompressHandlers: { zstd: (data, size) => decompress(data, new Uint8Array(Number(size))) },
  });
  return { handle, reader, ms: performance.now() - start };
}

/** The fastest of REPEATS reads of `file` with `query`: its count and ms. */
async function timed(file, query) {
  let best = { count: 0, ms: Infinity };
  for (let k = 0; k < REPEATS; k += 1) {
    const { handle, reader } = await opened(file);
    const start = performance.now();
    let count = 0;
    for await (const _message of reader.readMessages(query)) {
      count += 1;
    }
    const ms = performance.now() - start;
    await handle.close();
    if (ms < best.ms) {
      best = { count, ms };
    }
  }
  return best;
}

const [file, startText, endText, topic, windowTopic] = process.argv.slice(2);
if (!windowTopic) {
  console.error("usage: node seek_times.mjs FILE START_NS END_NS TOPIC WINDOW_TOPIC");
  process.exit(2);
}
const [startTime, endTime] = [BigInt(startText), BigInt(endText)];
let openMs = Infinity;
for (let k = 0; k < REPEATS; k += 1) {
  const { handle, ms } = await opened(file);
  await handle.close();
  openMs = Math.min(openMs, ms);
}
const window = await timed(file, { startTime, endTime });
const alone = await timed(file, { topics: [topic] });
const topicWindow = await timed(file, { topics: [windowTopic], startTime, endTime });
console.log(
  JSON.stringify({
    file,
    open_ms: openMs,
    window,
    topic: { topic, ...alone },
    topic_window: { topic: windowTopic, ...topicWindow },
  }),
);
