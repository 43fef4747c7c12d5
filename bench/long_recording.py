#!/usr/bin/env python3
"""How large a long run's recording is, and how fast the readers seek in it.

Usage:
    .venv/bin/python bench/long_recording.py [--duration-s S] [--scenario-bin PATH] [--json]

Runs `scenarios/pd_ur16e_joint_move.toml` with its top-level `duration_s`
set to S (default 600 s, 600 001 ticks at 1 kHz) into a temporary folder
(removed afterwards) with PATH (default target/release/scenario), then:

- sums the file's bytes by MCAP record type (chunks, message indexes, chunk
  indexes, the rest), read from the record headers;
- times the Python `mcap` reader's seeking reader (`make_reader`) and
  @mcap/core's `McapIndexedReader` (tests/node/seek_times.mjs, its packages
  installed with `npm ci` from tests/node's lockfile if they are missing)
  on the same three queries, each the fastest of 3: a window of 1 s of
  simulated time in the middle of the run, both ends included (every
  topic), `/events` alone (the whole run), and `/tick` within that window;
- times `PATH metrics FILE --json`, settle's own reader, which reads every
  message and rescores the run.

Prints a table, or with --json one JSON object
    {"duration_s", "run_s", "bytes", "by_record": {name: bytes},
     "python": {query: {"count", "ms"}}, "node": {...}, "settle_metrics_s"}.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Dict, Optional

from mcap.reader import make_reader

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "pd_ur16e_joint_move.toml"
NODE_DIR = ROOT / "tests" / "node"
REPEATS = 3
MAGIC = b"\x89MCAP0\r\n"
# MCAP's record opcodes (mcap.dev/spec), the ones that carry the size.
RECORDS = {0x06: "chunk", 0x07: "message index", 0x08: "chunk index"}


def long_scenario(duration_s: float) -> str:
    """The bundled UR16e joint move lasting `duration_s`."""
    text = SCENARIO.read_text()
    changed, n = re.subn(
        r"^duration_s = .*$", f"duration_s = {duration_s}", text, count=1, flags=re.M
    )
    if n != 1:
        raise SystemExit(f"{SCENARIO}: no top-level duration_s")
    return changed


def bytes_by_record(path: Path) -> Dict[str, int]:
    """The file's bytes by record type, each record's opcode, length and body."""
    sizes: Dict[str, int] = {}
    with path.open("rb") as f:
        if f.read(8) != MAGIC:
            raise SystemExit(f"{path}: not an MCAP file")
        sizes["magic"] = 16
        while True:
            head = f.read(9)
            if len(head) < 9:
                break
            opcode, length = struct.unpack("<BQ", head)
            name = RECORDS.get(opcode, "other")
            sizes[name] = sizes.get(name, 0) + 9 + length
            f.seek(length, 1)
            if opcode == 0x02:  # the footer: then the closing magic
                break
    return sizes


def python_queries(path: Path, start_ns: int, end_ns: int) -> Dict[str, Dict[str, float]]:
    """The fastest of REPEATS reads per query by the Python seeking reader."""
    queries = {
        "window": dict(starting_at=start_ns, ending_at=end_ns),
        "events": dict(topics=["/events"]),
        "tick_window": dict(topics=["/tick"], starting_at=start_ns, ending_at=end_ns),
    }
    out = {}
    for name, query in queries.items():
        best = {"count": 0, "ms": float("inf")}
        for _ in range(REPEATS):
            with path.open("rb") as f:
                start = time.perf_counter()
                count = sum(1 for _ in make_reader(f).iter_messages(**query))
                ms = 1e3 * (time.perf_counter() - start)
            if ms < best["ms"]:
                best = {"count": count, "ms": ms}
        out[name] = best
    return out


def node_queries(path: Path, start_ns: int, end_ns: int) -> Optional[Dict[str, Dict[str, float]]]:
    """The same queries through @mcap/core, or None without Node.js."""
    if shutil.which("node") is None or shutil.which("npm") is None:
        return None
    if not (NODE_DIR / "node_modules" / ".package-lock.json").exists():
        subprocess.run(["npm", "ci", "--silent"], cwd=NODE_DIR, check=True)
    times = json.loads(
        subprocess.run(
            ["node", str(NODE_DIR / "seek_times.mjs"), str(path), str(start_ns), str(end_ns),
             "/events", "/tick"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
    )
    return {
        "open": {"count": 0, "ms": times["open_ms"]},
        "window": times["window"],
        "events": {"count": times["topic"]["count"], "ms": times["topic"]["ms"]},
        "tick_window": {"count": times["topic_window"]["count"], "ms": times["topic_window"]["ms"]},
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration-s", type=float, default=600.0)
    parser.add_argument("--scenario-bin", type=Path, default=ROOT / "target/release/scenario")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if not args.scenario_bin.exists():
        raise SystemExit(f"{args.scenario_bin}: not built (cargo build --release)")
    with tempfile.TemporaryDirectory() as tmp:
        scenario = Path(tmp) / "long.toml"
        scenario.write_text(long_scenario(args.duration_s))
        run = Path(tmp) / "long.mcap"
        start = time.perf_counter()
        subprocess.run(
            [str(args.scenario_bin), "run", str(scenario), "--out", str(run)],
            check=True,
            stdout=subprocess.DEVNULL,
        )
        run_s = time.perf_counter() - start
        middle_ns = int(args.duration_s * 1e9 / 2)
        window = (middle_ns, middle_ns + 1_000_000_000)
        start = time.perf_counter()
        subprocess.run(
            [str(args.scenario_bin), "metrics", str(run), "--json"],
            check=True,
            stdout=subprocess.DEVNULL,
        )
        metrics_s = time.perf_counter() - start
        result = {
            "duration_s": args.duration_s,
            "run_s": run_s,
            "bytes": run.stat().st_size,
            "by_record": bytes_by_record(run),
            "python": python_queries(run, *window),
            "node": node_queries(run, *window),
            "settle_metrics_s": metrics_s,
        }
    if args.json:
        print(json.dumps(result))
        return 0
    mb = lambda n: f"{n / 1e6:.2f} MB"  # noqa: E731
    print(f"pd_ur16e_joint_move for {args.duration_s:g} s: {mb(result['bytes'])} "
          f"(recorded in {run_s:.1f} s)")
    for name, size in sorted(result["by_record"].items(), key=lambda kv: -kv[1]):
        print(f"  {name:<14} {mb(size)}")
    print(f"{'query':<34} {'Python mcap':>16} {'@mcap/core':>16}")
    labels = {
        "window": "1 s window, every topic",
        "events": "/events alone",
        "tick_window": "/tick in the 1 s window",
    }
    node = result["node"] or {}
    for key, label in labels.items():
        py = result["python"][key]
        js = node.get(key)
        js_text = f"{js['ms']:.1f} ms ({js['count']})" if js else "no Node.js"
        print(f"{label:<34} {py['ms']:>8.1f} ms ({py['count']}) {js_text:>16}")
    if node:
        print(f"@mcap/core opens the file in {node['open']['ms']:.1f} ms")
    print(f"settle metrics (reads every message): {result['settle_metrics_s']:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
