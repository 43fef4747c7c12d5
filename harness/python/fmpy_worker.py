#!/usr/bin/env python3
"""settle's fmpy worker: runs one FMU for the harness: FMI 2.0 co-simulation
or model exchange (integrated by `Exchange`, the native backend's integrator
operation for operation), or FMI 3.0 co-simulation.

The Rust harness starts it as `python -u harness/python/fmpy_worker.py` with
stdin and stdout as pipes (stderr goes to a log file) and drives it in
lock-step with its master clock.

Protocol
--------

Frames in both directions: a u32 little-endian payload length, then the payload. A payload is a 1-byte ASCII tag and a body. All floats are f64 little-endian, packed back to back.

Worker → harness, sent once right after start: `R` + UTF-8 JSON `{"python": "3.11.7", "fmpy": "0.3.32"}` (ready). If `import fmpy` fails it sends `E` + a message saying fmpy is not installed in <sys.executable> and how to fix it, then exits 1.

Harness → worker:
- `I` (init) + UTF-8 JSON: `{"fmu": "/abs/path/x.fmu", "instance": "settle", "start_time_s": 0.0, "start": [["Real", vr, value], ...], "inputs": [vr, ...], "input_values": n_in, "outputs": [["Real", [vr, ...], n_values], ...], "string_outputs": [vr, ...]}` — parameters/start values, each with its variable's type (the element name: Real, Integer, Boolean, String, Enumeration in FMI 2.0; Float64, Float32, Int8 … UInt64, Boolean, String, Enumeration in FMI 3.0); the value references of the float inputs (FMI 2.0 Real, FMI 3.0 Float64, scalar or array) and how many values they hold; the numeric outputs in groups of one type, each with its value references and how many values they hold; the String outputs (scalars). The worker: reads the model description (fmpy.read_model_description), extracts the FMU to a temporary folder (fmpy.extract), constructs fmpy.fmi2.FMU2Slave (FMU2Model for model exchange, fmpy.fmi3.FMU3Slave for FMI 3.0), instantiate(), setupExperiment(startTime=start_time_s) (FMI 2.0), enterInitializationMode(), sets the start values/parameters with the setter of each type, exitInitializationMode(), then gets the outputs. Reply: `V` + n_out f64 (the outputs at the start time) and the strings, or `E` + message.
- `S` (step) + f64 t, f64 h, then n_in f64 input values. The worker sets the inputs, calls doStep(t, h) (a model-exchange FMU: integrates it from t to t + h), gets the outputs. Reply `V` + n_out f64 (the output groups in order, each value as a float, a Boolean as 1.0 or 0.0), then per String output a u32 byte length and its UTF-8 bytes, or `E` + a message that names the failing call (e.g. `fmi2DoStep at t = 0.25 s returned fmi2Error`) plus any FMU log messages captured since the last step. When doStep returns fmi2Discard and fmi2GetBooleanStatus(fmi2Terminated) says the FMU ended the simulation, the reply is `T` + u8 0 + f64 t_last (fmi2GetRealStatus(fmi2LastSuccessfulTime)) + n_out f64 and the strings (the outputs at t_last); a discard without termination is an `E` that says so. A model-exchange FMU that asks to terminate (terminateSimulation), or an FMI 3.0 FMU whose fmi3DoStep sets terminateSimulation (with fmi3OK, fmi3Warning or fmi3Discard), replies `T` + u8 1 + f64 t (the time it asked at; FMI 3.0: lastSuccessfulTime) + the outputs there.
- `Q` (quit): terminate() and freeInstance() if instantiated, remove the extracted folder, reply `O` (empty body), exit 0. On EOF on stdin: same cleanup, exit 0.
After an `E` the worker stays alive and answers further frames (the harness will send `Q`).

Notes
-----

- The protocol stream is never written by anything else: at start the worker
  keeps a duplicate of fd 1 for the protocol and points fd 1 at stderr, so
  prints from Python, fmpy or the FMU's C code land in the log.
- FMI 2.0's rules for failed instances decide the cleanup on `Q`/EOF:
  after a call returned fmi2Error the instance only gets fmi2FreeInstance
  (no fmi2Terminate); after fmi2Fatal it gets no call at all (its memory may
  be corrupt). The extracted folder is removed either way; it is not when
  the worker is killed (a hung or crashed FMU), so give the worker a TMPDIR
  of its own and remove that afterwards.
- The step path allocates nothing it can avoid: frames are read into a
  preallocated buffer laid out so that the floats of a step frame are
  8-byte aligned, the inputs and outputs are ctypes arrays over the request
  and reply buffers, and fmpy's low-level `fmi2SetReal` / `fmi2DoStep` /
  `fmi2GetReal` are called directly (they raise fmpy's FMICallException
  for any status above fmi2Warning).
- The FMU's log messages are collected (and echoed to stderr); an `E` reply
  carries the ones logged since the current request began. The FMU is
  instantiated with loggingOn = fmi2True: some FMUs (pythonfmu's, for one)
  log nothing at all otherwise, not even the exception that failed a step.
- After a step call failed (fmi2Discard or worse), further steps are
  refused with `E`: FMI 2.0 allows no plain next step then.
- Keep the harness's driving thread and the worker on one CPU (e.g.
  sched_setaffinity on both): in lock-step only one of them runs at a time,
  and a message that has to wake the other CPU costs tens of microseconds
  on some virtual machines, several times the whole step.
"""

import os
import sys

# Before anything can print: keep the real stdout for the protocol and send
# fd 1 (Python's sys.stdout and any C code's printf) to stderr.
PROTOCOL_OUT = os.dup(1)
os.dup2(2, 1)

import ctypes  # noqa: E402
import io  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import shutil  # noqa: E402
import struct  # noqa: E402
import traceback  # noqa: E402
from pathlib import Path  # noqa: E402

HEADER = struct.Struct("<IB")  # payload length, tag
LENGTH = struct.Struct("<I")
HEADER_AT = 3  # frames are placed so that the body starts at byte 8 (aligned)
BODY_AT = HEADER_AT + HEADER.size
READ_AHEAD = 4096  # bytes read beyond the frame: a small frame takes one read
STATUS_NAMES = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
FMI2_DISCARD = 2
FMI2_ERROR = 3
FMI2_FATAL = 4
REQUIREMENTS = Path(__file__).resolve().parent / "requirements.txt"


def status_name(status: int, function: str = "fmi2") -> str:
    """The status as the standard of `function` (fmi2…, fmi3…) spells it."""
    prefix = function[:4]
    return prefix + STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else f"status {status}"


class ProtocolError(Exception):
    """A frame the harness should not have sent."""


class Channel:
    """Framed reads from fd 0 and writes to the protocol fd, without Python's
    text or buffered I/O.

    Frames are read into one buffer with the frame's header at byte
    `HEADER_AT`, so the body of every frame starts at byte `BODY_AT` (8): a
    step frame's floats are aligned and ctypes arrays view them in place.
    A read asks for up to `READ_AHEAD` bytes beyond what the current frame
    needs, so a small frame arrives in one read; as the harness works in
    lock-step, nothing else is there, and whatever is (at most `READ_AHEAD`
    bytes) is moved to the front for the next frame. A frame too large for
    the buffer (a big init) is read into a bytearray of its own, as the
    buffer cannot grow once ctypes arrays view it.
    """

    def __init__(self, capacity: int = 1 << 16):
        self._in = io.FileIO(0, "rb", closefd=False)
        self.buffer = bytearray(capacity)
        self._view = memoryview(self.buffer)
        self._end = HEADER_AT  # bytes [HEADER_AT, _end) hold received data
        self._consumed = HEADER_AT  # end of the current frame in the buffer
        self._large_body = None

    def read_frame(self):
        """The next frame's (tag, body length), or None at the end of input
        (also in the middle of a frame). The tag of an empty payload is -1."""
        if not self._fill(HEADER_AT + LENGTH.size):
            return None
        (length,) = LENGTH.unpack_from(self.buffer, HEADER_AT)
        frame_end = HEADER_AT + LENGTH.size + length
        if length == 0:
            self._consumed = frame_end
            return -1, 0
        if frame_end > len(self.buffer):
            return self._read_large_frame(length)
        if not self._fill(frame_end):
            return None
        self._consumed = frame_end
        return self.buffer[BODY_AT - 1], length - 1

    def body(self, length: int) -> bytes:
        """The body of the current frame."""
        if self._large_body is not None:
            return bytes(self._large_body)
        return bytes(self._view[BODY_AT:BODY_AT + length])

    def next_frame(self) -> None:
        """Drop the frame just handled (call before reading the next one)."""
        self._large_body = None
        rest = self._end - self._consumed
        if rest:
            self.buffer[HEADER_AT:HEADER_AT + rest] = self.buffer[self._consumed:self._end]
        self._end = HEADER_AT + rest

    def _fill(self, upto: int) -> bool:
        while self._end < upto:
            n = self._in.readinto(self._view[self._end:upto + READ_AHEAD])
            if not n:
                return False
            self._end += n
        return True

    def _read_large_frame(self, length: int):
        if not self._fill(BODY_AT):
            return None
        tag = self.buffer[BODY_AT - 1]
        body = bytearray(length - 1)
        have = self._end - BODY_AT  # all received so far is this frame's
        body[:have] = self._view[BODY_AT:self._end]
        view = memoryview(body)
        while have < len(body):
            n = self._in.readinto(view[have:])
            if not n:
                return None
            have += n
        self._end = self._consumed = HEADER_AT
        self._large_body = body
        return tag, length - 1


def write_all(data) -> None:
    """Write all of `data` (bytes or a memoryview) to the protocol fd, in one
    write unless the pipe takes less."""
    written = os.write(PROTOCOL_OUT, data)
    if written < len(data):
        view = memoryview(data)[written:]
        while view:
            view = view[os.write(PROTOCOL_OUT, view):]


def send(tag: bytes, body: bytes = b"") -> None:
    write_all(LENGTH.pack(1 + len(body)) + tag + body)


def send_error(message: str) -> None:
    sys.stderr.write(f"fmpy_worker: error reply: {message}\n")
    send(b"E", message.encode("utf-8", "replace"))


class Exchange:
    """A model-exchange FMU's integrator: the harness's native one
    (harness/src/fmu/native/exchange.rs), operation for operation, so that
    both backends give the same trajectory bit for bit. One classical RK4
    step from t to t + h (or to a time event inside it); an indicator that
    changed sides (z > 0, z <= 0) is bisected to CROSSING_TOLERANCE_S and
    the event handled at the bracket's far end; events run the event
    iteration to its fixed point."""

    CROSSING_TOLERANCE_S = 1e-12
    NODES = (0.0, 0.5, 0.5, 1.0)

    def __init__(self, fmu, states: int, indicators: int):
        from fmpy.fmi2 import fmi2Real

        self.fmu, self.c = fmu, fmu.component
        self.nx, self.nz = states, indicators
        self.x = (fmi2Real * states)()
        self.stage_state = (fmi2Real * states)()
        self.trial = (fmi2Real * states)()
        self.start = [0.0] * states
        self.stages = [(fmi2Real * states)() for _ in range(4)]
        self.z = (fmi2Real * indicators)()
        self.z_trial = (fmi2Real * indicators)()
        self.next_time_event = None

    def initialize(self, t: float) -> bool:
        """After exitInitializationMode: whether the model asked to terminate."""
        if self.iterate():
            return True
        self.read_states()
        self.indicators(t, self.x, self.z)
        return False

    def step(self, t: float, h: float):
        """Integrate from t to t + h; the time the model asked to terminate
        at, or None."""
        end = t + h
        while t < end:
            te = self.next_time_event
            time_event = te if te is not None and t < te <= end else None
            t1 = end if time_event is None else time_event
            self.start[:] = self.x
            self.integrate(t, t1 - t)
            if self.nz and self.indicators(t1, self.trial, self.z_trial) and self.crossed():
                t = self.locate(t, t1)
                event = True
            else:
                t = t1
                self.x[:] = self.trial
                enter, terminate = self.completed(t)
                if terminate:
                    return t
                event = enter or time_event is not None
            if event and self.event(t):
                return t
        self.set_state(end, self.x)
        return None

    def integrate(self, t: float, dt: float) -> None:
        stages, start, stage_state = self.stages, self.start, self.stage_state
        for k, node in enumerate(self.NODES):
            scale = node * dt
            for i in range(self.nx):
                previous = 0.0 if k == 0 else stages[k - 1][i]
                stage_state[i] = start[i] + scale * previous
            self.set_state(t + scale, stage_state)
            self.fmu.fmi2GetDerivatives(self.c, stages[k], self.nx)
        k1, k2, k3, k4 = stages
        for i in range(self.nx):
            self.trial[i] = start[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])

    def set_state(self, t: float, x) -> None:
        self.fmu.fmi2SetTime(self.c, t)
        if self.nx:
            self.fmu.fmi2SetContinuousStates(self.c, x, self.nx)

    def indicators(self, t: float, x, out) -> bool:
        """The indicators at (t, x) into out; True (there are some)."""
        if not self.nz:
            return False
        self.set_state(t, x)
        self.fmu.fmi2GetEventIndicators(self.c, out, self.nz)
        return True

    def crossed(self) -> bool:
        return any((a > 0.0) != (b > 0.0) for a, b in zip(self.z, self.z_trial))

    def locate(self, t0: float, t1: float) -> float:
        before, after = t0, t1
        after_state = list(self.trial)
        while after - before > self.CROSSING_TOLERANCE_S:
            middle = before + 0.5 * (after - before)
            if middle <= before or middle >= after:
                break
            self.integrate(t0, middle - t0)
            self.indicators(middle, self.trial, self.z_trial)
            if self.crossed():
                after = middle
                after_state = list(self.trial)
            else:
                before = middle
        self.x[:] = after_state
        self.set_state(after, self.x)
        return after

    def completed(self, t: float):
        """completedIntegratorStep at t: (enter event mode, terminate)."""
        self.set_state(t, self.x)
        enter, terminate = self.fmu.completedIntegratorStep()
        self.indicators(t, self.x, self.z)
        return enter, terminate

    def event(self, t: float) -> bool:
        """An event at t; whether the model asked to terminate."""
        self.fmu.enterEventMode()
        if self.iterate():
            return True
        self.read_states()
        self.indicators(t, self.x, self.z)
        return False

    def iterate(self) -> bool:
        """The event iteration, then continuous-time mode; whether the model
        asked to terminate."""
        needed = True
        while needed:
            needed, terminate, _, _, time_defined, time = self.fmu.newDiscreteStates()
            if terminate:
                return True
        self.next_time_event = time if time_defined else None
        self.fmu.enterContinuousTimeMode()
        return False

    def read_states(self) -> None:
        if self.nx:
            self.fmu.fmi2GetContinuousStates(self.c, self.x, self.nx)


class FmuCallError(Exception):
    """An FMI call that returned a status above fmi2Warning."""

    def __init__(self, function: str, status: int, where: str = "", then: str = ""):
        super().__init__(f"{function}{where} returned {status_name(status, function)}{then}")


class Plant:
    """One instantiated FMU and the preallocated arrays of its step."""

    def __init__(self, fmpy, channel: Channel):
        self._fmpy = fmpy
        self._channel = channel
        self.log = []  # FMU log messages since the current request began
        self.fmu = None
        self.exchange = None  # the integrator of a model-exchange FMU
        self.unzip_dir = None
        self.worst_status = 0  # the worst status an FMI call returned
        self.step_body_len = None  # set once an init has succeeded
        self.failure = None  # the failed step call, after which no step may follow
        self._logger = fmpy.fmi2.fmi2CallbackLoggerTYPE(self._log_message)
        self._callbacks = self._make_callbacks()

    # --- FMU log messages ---------------------------------------------------

    def _make_callbacks(self):
        """FMI callbacks whose logger collects into `self.log`; fmpy's native
        proxy formats the variadic message before it reaches Python."""
        from fmpy import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions)
        from fmpy.logging import addLoggerProxy

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = self._logger
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(callbacks))
        return callbacks

    def _log_message(self, _env, instance, status, category, message):
        """FMI 2.0's logger (its message formatted by fmpy's proxy)."""
        self._keep_log(f"[{status_name(status)}] {_text(instance)}", category, message)

    def _log_message3(self, _env, status, category, message):
        """FMI 3.0's logger: no instance name, the message formatted."""
        self._keep_log(f"[{status_name(status, 'fmi3')}]", category, message)

    def _keep_log(self, head: str, category, message) -> None:
        text = head + (f" ({_text(category)})" if category else "") + f": {_text(message)}"
        self.log.append(text)
        sys.stderr.write(f"fmu log: {text}\n")

    def describe(self, error: BaseException) -> str:
        """The reply text for an error: the failure and the FMU's log."""
        if isinstance(error, (FmuCallError, ProtocolError)):
            text = str(error)
        else:
            text = f"{type(error).__name__}: {error}"
        if self.log:
            text += "\nFMU log:" + "".join(
                "\n  " + message.replace("\n", "\n    ") for message in self.log)
        return text

    # --- init -----------------------------------------------------------------

    def init(self, request: dict) -> None:
        """Handle an `I` frame: load, instantiate and initialize the FMU and
        reply with the outputs at the start time."""
        if self.unzip_dir is not None:
            raise ProtocolError("init: this worker has loaded its FMU already (one init per worker)")
        fmpy = self._fmpy
        md = fmpy.read_model_description(request["fmu"])
        self.fmi3 = md.fmiVersion.startswith("3.")
        if md.coSimulation is None and (self.fmi3 or md.modelExchange is None):
            raise ProtocolError(f"init: {request['fmu']} has no interface settle runs "
                                "(FMI 2.0 co-simulation or model exchange, FMI 3.0 co-simulation)")
        self._check_references(md, request)
        self.unzip_dir = fmpy.extract(request["fmu"])
        start_time = float(request.get("start_time_s", 0.0))
        instance = request.get("instance", "settle")
        if self.fmi3:
            import fmpy.fmi3
            self.fmu = fmpy.fmi3.FMU3Slave(
                guid=md.guid, unzipDirectory=self.unzip_dir,
                modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance)
            self._call(self.fmu.instantiate, loggingOn=True, logMessage=self._log_message3)
        else:
            interface, kind = ((md.coSimulation, fmpy.fmi2.FMU2Slave) if md.coSimulation is not None
                               else (md.modelExchange, fmpy.fmi2.FMU2Model))
            self.fmu = kind(guid=md.guid, unzipDirectory=self.unzip_dir,
                            modelIdentifier=interface.modelIdentifier, instanceName=instance)
            self._call(self.fmu.instantiate, callbacks=self._callbacks, loggingOn=True)
            self._call(self.fmu.setupExperiment, startTime=start_time)
        if self.fmi3:
            self._call(self.fmu.enterInitializationMode, startTime=start_time)
        else:
            self._call(self.fmu.enterInitializationMode)
        for kind, vr, value in request.get("start", []):
            self._call(getattr(self.fmu, self._setter(kind)), [vr], [value])
        self._call(self.fmu.exitInitializationMode)
        if md.coSimulation is None:
            self.exchange = Exchange(self.fmu, len(md.derivatives), md.numberOfEventIndicators)
            if self._call(self.exchange.initialize, start_time):
                raise ProtocolError("init: the model asked to terminate in its initial "
                                    "event iteration")
        self._prepare_step(request["inputs"], request.get("input_values", len(request["inputs"])),
                           request["outputs"], request.get("string_outputs", []))
        self._call(self._get_outputs)
        self.step_body_len = 8 * (2 + self.n_in)
        self._send_values()

    def _check_references(self, md, request: dict) -> None:
        """Every value reference of the request is a variable of its type."""
        known = {(v.type, v.valueReference) for v in md.modelVariables}
        float_type = "Float64" if self.fmi3 else "Real"
        wanted = ([(float_type, vr, "inputs") for vr in request["inputs"]]
                  + [(kind, vr, "outputs") for kind, vrs, _ in request["outputs"] for vr in vrs]
                  + [("String", vr, "string_outputs") for vr in request.get("string_outputs", [])]
                  + [(kind, vr, "start") for kind, vr, _ in request.get("start", [])])
        for kind, vr, field in wanted:
            if (kind, vr) not in known:
                raise ProtocolError(f"init: {field}: no {kind} variable has valueReference {vr}")

    def _setter(self, kind: str) -> str:
        """The name of fmpy's setter of variables of type `kind`."""
        if self.fmi3:
            return "setInt64" if kind == "Enumeration" else "set" + kind
        return {"Real": "setReal", "Integer": "setInteger", "Enumeration": "setInteger",
                "Boolean": "setBoolean", "String": "setString"}[kind]

    def _getter(self, kind: str):
        """fmpy's low-level getter of variables of type `kind` and the ctypes
        type of their values."""
        if self.fmi3:
            import fmpy.fmi3
            name = "Int64" if kind == "Enumeration" else kind
            return getattr(self.fmu, "fmi3Get" + name), getattr(fmpy.fmi3, "fmi3" + name)
        from fmpy.fmi2 import fmi2Boolean, fmi2Integer, fmi2Real
        return {"Real": (self.fmu.fmi2GetReal, fmi2Real),
                "Integer": (self.fmu.fmi2GetInteger, fmi2Integer),
                "Enumeration": (self.fmu.fmi2GetInteger, fmi2Integer),
                "Boolean": (self.fmu.fmi2GetBoolean, fmi2Boolean)}[kind]

    def _call(self, function, *args, **kwargs):
        """Call an fmpy function, turning fmpy's FMICallException into an
        FmuCallError and remembering the worst status seen."""
        try:
            return function(*args, **kwargs)
        except self._fmpy.fmi1.FMICallException as e:
            self.worst_status = max(self.worst_status, e.status)
            raise FmuCallError(e.function, e.status) from e

    def _prepare_step(self, inputs: list, input_values: int, groups: list, strings: list) -> None:
        """The step's ctypes arrays: t, h and the inputs view the request
        buffer; the float outputs (Real, Float64) view a preallocated reply
        frame, the other groups have arrays of their own, copied into the
        frame after each get; the String outputs have theirs."""
        from ctypes import c_double
        from fmpy.fmi2 import fmi2String, fmi2ValueReference

        buffer = self._channel.buffer
        self.n_in = input_values
        self.n_out = sum(n for _, _, n in groups)
        if BODY_AT + 8 * (2 + self.n_in) > len(buffer):
            raise ProtocolError(f"init: a step frame with {self.n_in} inputs does not fit "
                                f"the {len(buffer)}-byte frame buffer")
        self.reply = bytearray(BODY_AT + 8 * self.n_out)
        HEADER.pack_into(self.reply, HEADER_AT, 1 + 8 * self.n_out, ord("V"))
        self.out_values = (c_double * self.n_out).from_buffer(self.reply, BODY_AT)
        self.reply_frame = memoryview(self.reply)[HEADER_AT:]
        component = self.fmu.component
        # Each group: its getter and arguments, its values, and where they
        # are copied into the frame (None: got straight into it).
        self.reads = []
        at = 0
        for kind, vrs, n in groups:
            get, ctype = self._getter(kind)
            vr_array = (fmi2ValueReference * len(vrs))(*vrs)
            if ctype is c_double:
                values, copy_at = (c_double * n).from_buffer(self.reply, BODY_AT + 8 * at), None
            else:
                values, copy_at = (ctype * n)(), at
            count = (n,) if self.fmi3 else ()
            self.reads.append((get, (component, vr_array, len(vrs), values) + count, values, copy_at))
            at += n
        self.string_outputs = None
        if strings:
            get = self.fmu.fmi3GetString if self.fmi3 else self.fmu.fmi2GetString
            values = (fmi2String * len(strings))()
            count = (len(strings),) if self.fmi3 else ()
            self.string_outputs = (get, (component, (fmi2ValueReference * len(strings))(*strings),
                                         len(strings), values) + count, strings, values)
        self.time_and_step = (c_double * 2).from_buffer(buffer, BODY_AT)
        in_values = (c_double * self.n_in).from_buffer(buffer, BODY_AT + 16)
        in_vrs = (fmi2ValueReference * len(inputs))(*inputs)
        if self.fmi3:
            self._prepare_fmi3_step(component, in_vrs, in_values)
        else:
            self.set_inputs = (self.fmu.fmi2SetReal, (component, in_vrs, len(inputs), in_values))

    def _prepare_fmi3_step(self, component, in_vrs, in_values) -> None:
        """fmi3SetFloat64's arguments (None without inputs) and fmi3DoStep's
        flags, which the step reads back."""
        from fmpy.fmi3 import fmi3Boolean, fmi3Float64

        self.set_inputs = None
        if len(in_vrs):
            self.set_inputs = (self.fmu.fmi3SetFloat64,
                               (component, in_vrs, len(in_vrs), in_values, self.n_in))
        self.event, self.terminate, self.early = fmi3Boolean(), fmi3Boolean(), fmi3Boolean()
        self.last_time = fmi3Float64()
        self.step_flags = (True, ctypes.byref(self.event), ctypes.byref(self.terminate),
                           ctypes.byref(self.early), ctypes.byref(self.last_time))

    def _get_outputs(self) -> None:
        """Get the outputs into the reply frame, group by group."""
        out = self.out_values
        for get, args, values, at in self.reads:
            get(*args)
            if at is not None:
                for value in values:
                    out[at] = value
                    at += 1
        if self.string_outputs is not None:
            get, args, _, _ = self.string_outputs
            get(*args)

    def _strings(self) -> bytes:
        """The String outputs got last, each a u32 byte length and its bytes."""
        if self.string_outputs is None:
            return b""
        get, _, vrs, values = self.string_outputs
        parts = []
        for vr, value in zip(vrs, values):
            if value is None:
                function = "fmi3GetString" if self.fmi3 else "fmi2GetString"
                raise ProtocolError(f"{function} gave no string for value reference {vr}")
            parts.append(struct.pack("<I", len(value)) + value)
        return b"".join(parts)

    def _send_values(self) -> None:
        """Reply `V` with the outputs got last: the preallocated frame, or
        the numbers and the String outputs after them."""
        if self.string_outputs is None:
            write_all(self.reply_frame)
        else:
            send(b"V", bytes(self.out_values) + self._strings())

    # --- step -------------------------------------------------------------------

    def step(self, body_length: int) -> None:
        """Handle an `S` frame (its body is in the channel's buffer)."""
        if body_length != self.step_body_len:
            raise ProtocolError(self._step_problem(body_length))
        if self.fmi3:
            self._step3()
            return
        fmu = self.fmu
        component = fmu.component
        t = self.time_and_step[0]
        try:
            set_inputs, args = self.set_inputs
            set_inputs(*args)
            if self.exchange is None:
                fmu.fmi2DoStep(component, t, self.time_and_step[1], 1)
            else:
                asked = self.exchange.step(t, self.time_and_step[1])
                if asked is not None:
                    self._get_outputs()
                    self.step_body_len = None  # the model ended the simulation
                    send(b"T", struct.pack("<Bd", 1, asked) + bytes(self.out_values)
                         + self._strings())
                    return
            self._get_outputs()
        except self._fmpy.fmi1.FMICallException as e:
            self.worst_status = max(self.worst_status, e.status)
            self.step_body_len = None  # FMI allows no further steps
            self.failure = FmuCallError(e.function, e.status, f" at t = {t:.12g} s")
            if e.function == "fmi2DoStep" and e.status == FMI2_DISCARD:
                self._ended(t)
                return
            raise self.failure from e
        self._send_values()

    def _step3(self) -> None:
        """An FMI 3.0 step: set the inputs, fmi3DoStep, and reply `V`, or
        `T` when the FMU set terminateSimulation (with fmi3OK, fmi3Warning
        or fmi3Discard), or `E`."""
        fmu = self.fmu
        t, h = self.time_and_step[0], self.time_and_step[1]
        self.terminate.value = self.early.value = False
        self.last_time.value = t + h
        try:
            if self.set_inputs is not None:
                set_inputs, args = self.set_inputs
                set_inputs(*args)
            status = 0
            try:
                fmu.fmi3DoStep(fmu.component, t, h, *self.step_flags)
            except self._fmpy.fmi1.FMICallException as e:
                if e.function != "fmi3DoStep" or e.status != FMI2_DISCARD:
                    raise
                status = e.status
            if self.terminate.value:
                self.worst_status = max(self.worst_status, status)
                self.step_body_len = None  # the FMU ended the simulation
                self._get_outputs()
                send(b"T", struct.pack("<Bd", 1, self.last_time.value) + bytes(self.out_values)
                     + self._strings())
                return
            if status == FMI2_DISCARD or self.early.value:
                self.worst_status = max(self.worst_status, status)
                self.step_body_len = None  # FMI allows no plain next step
                self.failure = FmuCallError(
                    "fmi3DoStep", status, f" at t = {t:.12g} s",
                    " without terminateSimulation: the step was not taken, and settle does "
                    "not retry it" if status else
                    f" with earlyReturn at t = {self.last_time.value:.12g} s, which settle "
                    "did not allow (earlyReturnAllowed = false)")
                raise self.failure
            self._get_outputs()
        except self._fmpy.fmi1.FMICallException as e:
            self.worst_status = max(self.worst_status, e.status)
            self.step_body_len = None  # FMI allows no further steps
            self.failure = FmuCallError(e.function, e.status, f" at t = {t:.12g} s")
            raise self.failure from e
        self._send_values()

    def _ended(self, t: float) -> None:
        """After fmi2DoStep from `t` returned fmi2Discard: reply `T` with the
        last successful time and the outputs there if the FMU says it
        terminated, else fail saying it did not."""
        from fmpy.fmi2 import fmi2Boolean, fmi2LastSuccessfulTime, fmi2Real, fmi2Terminated

        fmu = self.fmu
        terminated, t_last = fmi2Boolean(0), fmi2Real(0.0)
        try:
            fmu.fmi2GetBooleanStatus(fmu.component, fmi2Terminated, ctypes.byref(terminated))
        except self._fmpy.fmi1.FMICallException as e:
            raise FmuCallError(
                "fmi2DoStep", FMI2_DISCARD, f" at t = {t:.12g} s",
                f", and fmi2GetBooleanStatus(fmi2Terminated) returned {status_name(e.status)}"
            ) from e
        if not terminated.value:
            raise FmuCallError(
                "fmi2DoStep", FMI2_DISCARD, f" at t = {t:.12g} s",
                " without terminating (fmi2GetBooleanStatus(fmi2Terminated) is false): "
                "the step was not taken, and settle does not retry it")
        self._call(fmu.fmi2GetRealStatus, fmu.component, fmi2LastSuccessfulTime,
                   ctypes.byref(t_last))
        self._call(self._get_outputs)
        send(b"T", struct.pack("<Bd", 0, t_last.value) + bytes(self.out_values)
             + self._strings())

    def _step_problem(self, body_length: int) -> str:
        if self.failure is not None:
            return f"step: the FMU cannot step any more: {self.failure}"
        if self.step_body_len is None:
            return "step: no initialized FMU (the init failed or was not sent)"
        return (f"step: body of {body_length} bytes, expected {self.step_body_len} "
                f"(t, h and {self.n_in} inputs)")

    # --- quit ---------------------------------------------------------------------

    def close(self) -> None:
        """Terminate and free the instance as far as FMI allows after the
        statuses seen, then remove the extracted folder."""
        fmu, self.fmu = self.fmu, None
        self.step_body_len = None
        try:
            if fmu is not None and fmu.component is not None:
                if self.worst_status < FMI2_ERROR:
                    self._terminate(fmu)
                if self.worst_status < FMI2_FATAL:
                    fmu.freeInstance()
        finally:
            if self.unzip_dir is not None:
                shutil.rmtree(self.unzip_dir, ignore_errors=True)
                self.unzip_dir = None

    def _terminate(self, fmu) -> None:
        try:
            self._call(fmu.terminate)
        except FmuCallError as e:
            sys.stderr.write(f"fmpy_worker: {self.describe(e)}\n")


def _text(value) -> str:
    return value.decode("utf-8", "replace") if isinstance(value, bytes) else str(value or "")


def import_fmpy():
    """fmpy, or None after telling the harness that it is missing."""
    try:
        import fmpy
        import fmpy.fmi1
        import fmpy.fmi2
        import fmpy.logging  # noqa: F401  (the native logger proxy)
    except ImportError as e:
        fix = f"{sys.executable} -m pip install -r {REQUIREMENTS}"
        if os.environ.get("SETTLE_PYTHON"):
            fix += " (or unset SETTLE_PYTHON, which names this interpreter, to use settle's own .venv)"
        send_error(f"fmpy is not installed in {sys.executable} ({type(e).__name__}: {e}). "
                   f"Install the harness's Python packages into that interpreter: {fix}")
        return None
    return fmpy


def serve(fmpy, channel: Channel) -> None:
    """Answer frames until `Q` or the end of input."""
    plant = Plant(fmpy, channel)
    read_frame, next_frame, step, log = channel.read_frame, channel.next_frame, plant.step, plant.log
    try:
        while True:
            frame = read_frame()
            if frame is None:
                sys.stderr.write("fmpy_worker: end of input, quitting\n")
                return
            tag, length = frame
            if log:
                log.clear()
            if tag == 0x53:  # "S", the frequent one first
                try:
                    step(length)
                except Exception as e:
                    report(plant, e)
            elif tag == 0x49:  # "I"
                try:
                    plant.init(json.loads(channel.body(length)))
                except Exception as e:
                    report(plant, e)
            elif tag == 0x51:  # "Q"
                close_quietly(plant)
                send(b"O")
                return
            elif tag == -1:
                report(plant, ProtocolError("empty payload (a frame needs at least its tag)"))
            else:
                report(plant, ProtocolError(f"unknown frame tag {bytes([tag])!r}"))
            next_frame()
    finally:
        close_quietly(plant)


def report(plant: Plant, error: Exception) -> None:
    """Reply `E` for an error (with the traceback in the log unless it is an
    FMI status or a protocol error, which say all there is)."""
    if not isinstance(error, (FmuCallError, ProtocolError)):
        traceback.print_exc()
    send_error(plant.describe(error))


def close_quietly(plant: Plant) -> None:
    try:
        plant.close()
    except Exception as e:
        traceback.print_exc()
        sys.stderr.write(f"fmpy_worker: cleanup failed: {plant.describe(e)}\n")


def main() -> int:
    fmpy = import_fmpy()
    if fmpy is None:
        return 1
    send(b"R", json.dumps({"python": platform.python_version(),
                           "fmpy": fmpy.__version__}).encode("utf-8"))
    serve(fmpy, Channel())
    return 0


if __name__ == "__main__":
    status = main()
    # Leave without the interpreter's finalization: a PythonFMU FMU's
    # binary, unloaded by fmi2FreeInstance, may leave objects behind whose
    # teardown then crashes the process (seen now and then under load).
    # Everything is written: the protocol with os.write, the log flushed.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)
