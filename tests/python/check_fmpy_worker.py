#!/usr/bin/env python3
"""Checks settle's fmpy worker by playing the harness side of its protocol.

Usage:
    python check_fmpy_worker.py SPRING_DAMPER_FMU [--python PY] [--bench N]

SPRING_DAMPER_FMU is tests/fmu/spring_damper.py built by
tests/python/build_test_fmus.py. The worker (harness/python/fmpy_worker.py,
protocol in its docstring) runs under PY (default: this interpreter), which
needs fmpy. Each check starts its own worker with stdin/stdout as pipes,
stderr to a log file and TMPDIR pointing at an empty folder (so that leftover
extracted FMUs show), and covers:

- ready, init (parameters and start values, outputs at the start time),
  steps that match `check_fmu.py` (fmpy.simulate_fmu on the same FMU), quit:
  `O`, exit status 0, extracted folder removed; the FMU's print ends up in the
  log, not in the protocol
- end of input: exit status 0, folder removed
- protocol errors (unknown tag, empty payload, step before init, a step of
  the wrong length, unknown value references, a missing FMU): `E`, and the
  worker answers the next frame
- an FMU that fails (fail_at_s): `E` naming fmi2DoStep, the time, the status
  and the FMU's log; further steps refused; `Q` still ends with status 0
- an FMU that hangs (hang_at_s): no reply, the worker is alive
- an FMU that crashes its process (crash_at_s): end of the worker's output,
  killed by SIGKILL
- a Python without fmpy (`--python` of one, if found): `E` and exit status 1

With --bench N it also times N steps of the worker round trip on the FMU (best
of 3) and reports the CPU time per step of the worker (from /proc) and of this
driver (whose Python costs more than a Rust harness would). Run it under
`taskset -c 0` to keep both on one CPU.

Prints one JSON object: {"checks": {name: "ok" or the failure}, "bench": {...}};
exit status 0 when every check passed, 1 otherwise.
"""

import argparse
import json
import os
import select
import shutil
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent.parent
WORKER = ROOT / "harness" / "python" / "fmpy_worker.py"
CHECK_FMU = ROOT / "tests" / "python" / "check_fmu.py"
LENGTH = struct.Struct("<I")
TIMEOUT_S = 30.0


class WorkerError(Exception):
    """An `E` reply."""


class Worker:
    """A running fmpy worker and the harness side of its protocol."""

    def __init__(self, python: str, scratch: Path):
        self.tmp = Path(tempfile.mkdtemp(dir=scratch, prefix="worker-tmp-"))
        self.log_path = scratch / f"{self.tmp.name}.log"
        with open(self.log_path, "wb") as log:
            self.process = subprocess.Popen(
                [python, "-u", str(WORKER)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                stderr=log, bufsize=0, env={**os.environ, "TMPDIR": str(self.tmp)})
        self._out = self.process.stdin.fileno()
        self._in = self.process.stdout.fileno()

    def send(self, tag: bytes, body: bytes = b"") -> None:
        self.write(LENGTH.pack(len(tag) + len(body)) + tag + body)

    def write(self, frame) -> None:
        """Write a whole frame (a step frame is 29 bytes: one pipe write)."""
        os.write(self._out, frame)

    def recv(self, timeout: float = TIMEOUT_S):
        """The next (tag, body); EOFError at the end of the worker's output,
        TimeoutError if nothing complete arrives in time."""
        deadline = time.monotonic() + timeout
        (length,) = LENGTH.unpack(self._read(4, deadline))
        payload = self._read(length, deadline)
        return payload[:1], payload[1:]

    def _read(self, n: int, deadline: float) -> bytes:
        data = b""
        while len(data) < n:
            if not select.select([self._in], [], [], max(0.0, deadline - time.monotonic()))[0]:
                raise TimeoutError(f"no reply within the timeout (worker log: {self.log_path})")
            chunk = os.read(self._in, n - len(data))
            if not chunk:
                raise EOFError("the worker's output ended")
            data += chunk
        return data

    def expect(self, tag: bytes) -> bytes:
        """The body of the next reply, which must carry `tag` (an `E` raises)."""
        got, body = self.recv()
        if got == b"E":
            raise WorkerError(body.decode("utf-8"))
        if got != tag:
            raise AssertionError(f"expected a {tag!r} reply, got {got!r} {body[:200]!r}")
        return body

    def ready(self) -> dict:
        return json.loads(self.expect(b"R"))

    def init(self, request: dict) -> list:
        self.send(b"I", json.dumps(request).encode("utf-8"))
        return floats(self.expect(b"V"))

    def step(self, t: float, h: float, inputs: list) -> list:
        self.send(b"S", struct.pack(f"<{2 + len(inputs)}d", t, h, *inputs))
        return floats(self.expect(b"V"))

    def error_reply(self) -> str:
        """The text of the next reply, which must be an `E`."""
        try:
            body = self.expect(b"E")
        except WorkerError as e:
            return str(e)
        raise AssertionError(f"expected an E reply, got {body!r}")

    def quit(self) -> int:
        self.send(b"Q")
        assert self.expect(b"O") == b"", "the O reply has a body"
        return self.wait()

    def wait(self, timeout: float = TIMEOUT_S) -> int:
        return self.process.wait(timeout)

    def leftovers(self) -> list:
        """What the worker left in its TMPDIR."""
        return sorted(p.name for p in self.tmp.iterdir())

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()


def floats(body: bytes) -> list:
    assert len(body) % 8 == 0, f"a V body of {len(body)} bytes"
    return list(struct.unpack(f"<{len(body) // 8}d", body))


class SpringDamperFmu:
    """The test FMU's path and value references."""

    def __init__(self, path: Path):
        from fmpy import read_model_description

        self.path = path.resolve()
        self.vr = {v.name: v.valueReference for v in read_model_description(str(path)).modelVariables}

    def request(self, **parameters) -> dict:
        """An init request: force in, x and v out, Real parameters by name."""
        return {"fmu": str(self.path), "instance": "settle", "start_time_s": 0.0,
                "start": [["Real", self.vr[name], value] for name, value in parameters.items()],
                "inputs": [self.vr["force"]], "input_values": 1,
                "outputs": [["Real", [self.vr["x"], self.vr["v"]], 2]]}


# --- checks ---------------------------------------------------------------------
# Each takes (fmu, start) where start() returns a new Worker that has sent
# its ready frame, and raises AssertionError (or anything else) on failure.

def check_run_matches_fmpy(fmu, start):
    w = start()
    assert w.init(fmu.request(x0_m=0.1)) == [0.1, 0.0], "outputs at the start time"
    w.quit()
    w = start()
    steps, h, force = 200, 0.005, 1.0
    assert w.init(fmu.request()) == [0.0, 0.0]
    ours = [w.step(i * h, h, [force]) for i in range(steps)]
    status = w.quit()
    assert status == 0, f"exit status {status} after Q; worker log: {w.log()[-2000:]}"
    assert w.leftovers() == [], f"left in TMPDIR: {w.leftovers()}"
    assert "SpringDamper settle: initialized" in w.log(), "the FMU's print is not in the log"
    reference = run_check_fmu(fmu.path, steps, h, force)
    for i, (x, v) in enumerate(ours):
        ref = (reference["x"][i + 1], reference["v"][i + 1])
        assert abs(x - ref[0]) <= 1e-12 and abs(v - ref[1]) <= 1e-12, \
            f"step {i}: worker {(x, v)}, fmpy.simulate_fmu {ref}"


def run_check_fmu(fmu: Path, steps: int, h: float, force: float) -> dict:
    out = subprocess.run(
        [sys.executable, str(CHECK_FMU), str(fmu), "--steps", str(steps), "--step", str(h),
         "--input", f"force={force}", "--outputs", "x,v"],
        capture_output=True, text=True, check=True, timeout=120)
    return json.loads(out.stdout)


def check_end_of_input(fmu, start):
    w = start()
    w.init(fmu.request())
    w.step(0.0, 0.01, [1.0])
    w.process.stdin.close()
    assert w.wait() == 0, "exit status after the end of input"
    assert w.leftovers() == [], f"left in TMPDIR: {w.leftovers()}"


def check_protocol_errors(fmu, start):
    w = start()
    w.send(b"X", b"junk")
    assert "unknown frame tag b'X'" in w.error_reply()
    w.send(b"")
    assert "empty payload" in w.error_reply()
    w.send(b"S", struct.pack("<3d", 0.0, 0.01, 1.0))
    assert "no initialized FMU" in w.error_reply()
    bad = fmu.request()
    bad["outputs"] = [["Real", [99], 1]]
    w.send(b"I", json.dumps(bad).encode())
    assert "no Real variable has valueReference 99" in w.error_reply()
    w.send(b"I", json.dumps({**fmu.request(), "fmu": "/nonexistent/x.fmu"}).encode())
    assert "FileNotFoundError" in w.error_reply()
    assert w.init(fmu.request()) == [0.0, 0.0], "an init after failed ones"
    w.send(b"S", struct.pack("<2d", 0.0, 0.01))
    assert "expected 24" in w.error_reply()
    w.step(0.0, 0.01, [1.0])
    assert w.quit() == 0


def check_failing_fmu(fmu, start):
    w = start()
    w.init(fmu.request(fail_at_s=0.25))
    for i in range(5):
        w.step(i * 0.05, 0.05, [1.0])
    w.send(b"S", struct.pack("<3d", 0.25, 0.05, 1.0))
    error = w.error_reply()
    assert error.startswith("fmi2DoStep at t = 0.25 s returned fmi2Fatal"), error
    assert "injected failure at t = 0.25 s" in error, f"the FMU's log is missing: {error}"
    w.send(b"S", struct.pack("<3d", 0.3, 0.05, 1.0))
    assert "cannot step any more" in w.error_reply()
    status = w.quit()
    assert status == 0, f"exit status {status} after Q on a failed FMU; worker log: {w.log()[-2000:]}"
    assert w.leftovers() == [], f"left in TMPDIR: {w.leftovers()}"


def check_hanging_fmu(fmu, start):
    w = start()
    w.init(fmu.request(hang_at_s=0.0))
    w.send(b"S", struct.pack("<3d", 0.0, 0.01, 1.0))
    try:
        w.recv(timeout=1.0)
    except TimeoutError:
        pass
    else:
        raise AssertionError("a hung FMU replied")
    assert w.process.poll() is None, "the worker of a hung FMU exited"
    w.kill()


def check_crashing_fmu(fmu, start):
    w = start()
    w.init(fmu.request(crash_at_s=0.01))
    w.step(0.0, 0.01, [1.0])
    w.send(b"S", struct.pack("<3d", 0.01, 0.01, 1.0))
    try:
        w.recv()
    except EOFError:
        pass
    else:
        raise AssertionError("a crashed FMU replied")
    assert w.wait() == -9, f"exit status {w.process.returncode}, expected SIGKILL"


def check_missing_fmpy(python: str, scratch: Path):
    w = Worker(python, scratch)
    error = w.error_reply()
    assert error.startswith(f"fmpy is not installed in {python}"), error
    assert "-m pip install -r" in error, error
    assert w.wait() == 1


def python_without_fmpy():
    """A Python 3 on PATH that cannot import fmpy, or None."""
    for name in ("python3", "python"):
        path = shutil.which(name, path=os.defpath)
        if path and subprocess.run([path, "-c", "import fmpy"], capture_output=True).returncode:
            return path
    return None


# --- bench ---------------------------------------------------------------------

def bench(fmu, start, steps: int) -> dict:
    """The round trip per step over the pipes (best of 3) and the CPU time
    per step of the worker and of this driver (over all 3 repetitions)."""
    w = start()
    w.init(fmu.request())
    h = 1e-3
    step = struct.Struct("<IB3d")  # length 25, "S", t, h, force
    frame = bytearray(step.size)
    best = float("inf")
    cpu_before, own_cpu_before = process_cpu_s(w.process.pid), time.process_time()
    for _ in range(3):
        t0 = time.perf_counter()
        for i in range(steps):
            step.pack_into(frame, 0, 25, 0x53, i * h, h, 1.0)
            w.write(frame)
            w.recv()
        best = min(best, time.perf_counter() - t0)
    worker_cpu = (process_cpu_s(w.process.pid) - cpu_before) / (3 * steps)
    own_cpu = (time.process_time() - own_cpu_before) / (3 * steps)
    w.quit()
    return {"steps": steps, "round_trip_us_per_step": best / steps * 1e6,
            "worker_cpu_us_per_step": worker_cpu * 1e6,
            "driver_cpu_us_per_step": own_cpu * 1e6}


def process_cpu_s(pid: int) -> float:
    """User plus system CPU time of a process, from /proc (10 ms resolution)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main() -> int:
    parser = argparse.ArgumentParser(description="Check settle's fmpy worker.")
    parser.add_argument("fmu", type=Path, help="SpringDamper.fmu")
    parser.add_argument("--python", default=sys.executable, help="the worker's interpreter")
    parser.add_argument("--bench", type=int, metavar="N", help="also time N steps")
    args = parser.parse_args()
    fmu = SpringDamperFmu(args.fmu)
    scratch = Path(tempfile.mkdtemp(prefix="check-fmpy-worker-"))
    workers = []

    def start() -> Worker:
        w = Worker(args.python, scratch)
        workers.append(w)
        ready = w.ready()
        assert set(ready) == {"python", "fmpy"}, f"ready: {ready}"
        return w

    checks = {}
    try:
        for check in (check_run_matches_fmpy, check_end_of_input, check_protocol_errors,
                      check_failing_fmu, check_hanging_fmu, check_crashing_fmu):
            checks[check.__name__[len("check_"):]] = run(check, fmu, start)
        other = python_without_fmpy()
        if other:
            checks["missing_fmpy"] = run(check_missing_fmpy, other, scratch)
        result = {"checks": checks}
        if args.bench:
            result["bench"] = bench(fmu, start, args.bench)
    finally:
        for w in workers:
            w.kill()
        shutil.rmtree(scratch, ignore_errors=True)
    print(json.dumps(result, indent=2))
    return 0 if all(v == "ok" for v in checks.values()) else 1


def run(check, *args) -> str:
    try:
        check(*args)
        return "ok"
    except Exception as e:
        return f"{type(e).__name__}: {e}"


if __name__ == "__main__":
    sys.exit(main())
