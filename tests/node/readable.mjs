// An IReadable (what @mcap/core's McapIndexedReader reads through) over a
// file opened with node:fs/promises.

/** An IReadable over the open file `handle` of `size` bytes. */
export function readable(handle, size) {
  return {
    size: async () => BigInt(size),
    read: async (offset, length) => {
      const buffer = new Uint8Array(Number(length));
      await handle.read(buffer, 0, buffer.length, Number(offset));
      return buffer;
    },
  };
}
