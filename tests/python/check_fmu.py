#!/usr/bin/env python3
"""Independent check of an FMI 2.0 or FMI 3.0 FMU with fmpy.

Usage:
    python check_fmu.py FMU --steps N --step S [--input NAME=VALUE ...] [--start NAME=VALUE ...]
                        [--relative-tolerance R] --outputs NAME[,NAME...]

1. Validates FMU with `fmpy.validation.validate_fmu` (the model description:
   XML schema, variable names, ModelStructure, start values,
   causality/variability/initial combinations, units; not the binaries).
   Any problem, or a named input or output that the FMU does not have:
   prints the problems to stderr, one a line, and exits 1.
2. Simulates it with `fmpy.simulate_fmu` from t = 0 for N communication steps
   of S seconds (`output_interval=S`, `stop_time=N*S`), each named input held
   at its constant VALUE (`input=` a structured array with "time" and the
   input names; inputs not named keep their start values), each `--start`
   parameter set to its VALUE (`start_values=`; `true`/`false` for a
   Boolean, an integer for an integer, any other text for a String),
   recording the named outputs. A model-exchange FMU (one without
   a co-simulation interface) is simulated with fmpy's default solver,
   CVode (to relative tolerance R if given, else fmpy's default), whose
   results also hold the instants of its events. An FMU that ends the simulation
   itself (fmi2Discard, then fmi2Terminated; FMI 3.0's terminateSimulation)
   ends the lists there, as simulate_fmu records it (for FMI 3.0 at the end
   of the communication step that ended it).

Prints one JSON object to stdout:
    {"time": [t0, ..., tN], "NAME": [...], ...}
with N + 1 samples per list (the start time included; fewer if the FMU
ended the simulation, more for the events of a model-exchange FMU); a
sample of an FMI 3.0 array is a list. A value that is not finite is null.

Names are the FMU's variable names, e.g. `tau[0]` or `q[0]`. Exit status: 0
on success, 1 for validation problems or a failed simulation, 2 for bad
command-line arguments.

Needs fmpy (harness/python/requirements.txt). Whatever the FMU prints to
stdout (a pythonfmu model's print, fmpy's default FMU logger) is sent to
stderr, so stdout carries only the JSON object.
"""

import os
import sys

# Keep the real stdout for the result; anything else printed goes to stderr.
RESULT_OUT = os.fdopen(os.dup(1), "w")
os.dup2(2, 1)

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import shutil  # noqa: E402


def parse_args(argv):
    parser = argparse.ArgumentParser(description="Validate and simulate an FMU with fmpy.")
    parser.add_argument("fmu", help="the .fmu file")
    parser.add_argument("--steps", type=int, required=True, help="number of communication steps N")
    parser.add_argument("--step", type=float, required=True, help="communication step S [s]")
    parser.add_argument("--input", action="append", default=[], metavar="NAME=VALUE",
                        help="hold input NAME at VALUE (repeatable)")
    parser.add_argument("--start", action="append", default=[], metavar="NAME=VALUE",
                        help="set parameter NAME to VALUE, a number, true/false or a string "
                             "(repeatable)")
    parser.add_argument("--relative-tolerance", type=float, default=None, metavar="R",
                        help="the solver's relative tolerance (model exchange)")
    parser.add_argument("--outputs", required=True, metavar="NAME[,NAME...]",
                        help="comma-separated variables to record")
    args = parser.parse_args(argv)
    if args.steps < 1 or not args.step > 0:
        parser.error("--steps must be >= 1 and --step > 0")
    args.inputs = [parse_input(parser, item) for item in args.input]
    args.starts = dict(parse_start(parser, item) for item in args.start)
    args.outputs = [name for name in args.outputs.split(",") if name]
    if not args.outputs:
        parser.error("--outputs names no variable")
    return args


def parse_input(parser, item: str):
    name, sep, value = item.rpartition("=")
    try:
        if not sep or not name:
            raise ValueError
        return name, float(value)
    except ValueError:
        parser.error(f"--input {item!r}: expected NAME=VALUE with a number")


def parse_start(parser, item: str):
    name, sep, value = item.rpartition("=")
    if not sep or not name:
        parser.error(f"--start {item!r}: expected NAME=VALUE")
    if value in ("true", "false"):
        return name, value == "true"
    for number in (int, float):
        try:
            return name, number(value)
        except ValueError:
            pass
    return name, value


def constant_input(inputs, stop_time: float):
    """fmpy's input signal: a structured array holding each input constant."""
    import numpy as np

    if not inputs:
        return None
    dtype = [("time", np.float64)] + [(name, np.float64) for name, _ in inputs]
    values = tuple(value for _, value in inputs)
    return np.array([(0.0,) + values, (stop_time,) + values], dtype=dtype)


def simulate(args):
    """The result rows of fmpy.simulate_fmu, through the FMU's co-simulation
    interface, or its model exchange one (CVode) if it has no other. The
    FMU is extracted here and removed afterwards (simulate_fmu leaves its
    folder behind on a failure)."""
    import fmpy

    stop_time = args.steps * args.step
    md = fmpy.read_model_description(args.fmu)
    fmi_type = "CoSimulation" if md.coSimulation is not None else "ModelExchange"
    unzip_dir = fmpy.extract(args.fmu)
    try:
        return fmpy.simulate_fmu(
            unzip_dir, fmi_type=fmi_type, stop_time=stop_time,
            output_interval=args.step, input=constant_input(args.inputs, stop_time),
            start_values=args.starts, relative_tolerance=args.relative_tolerance,
            output=args.outputs)
    finally:
        shutil.rmtree(unzip_dir, ignore_errors=True)


def unknown_names(fmu: str, inputs, outputs):
    """The named inputs that are no input variables and the named outputs
    that are no variables of the FMU, as messages."""
    from fmpy import read_model_description

    causality = {v.name: v.causality for v in read_model_description(fmu).modelVariables}
    problems = [f"--input {name}: the FMU has no input named {name!r}"
                for name, _ in inputs if causality.get(name) != "input"]
    problems += [f"--outputs: the FMU has no variable named {name!r}"
                 for name in outputs if name not in causality]
    return problems


def finite_or_none(value):
    """A sample as JSON: a float (None if not finite), or a list of them."""
    if getattr(value, "shape", ()) != ():
        return [finite_or_none(v) for v in value]
    value = float(value)
    return value if math.isfinite(value) else None


def main(argv) -> int:
    args = parse_args(argv)
    from fmpy.validation import validate_fmu

    problems = validate_fmu(str(args.fmu)) or unknown_names(args.fmu, args.inputs, args.outputs)
    if problems:
        for problem in problems:
            print(f"{args.fmu}: {problem}", file=sys.stderr)
        return 1
    try:
        result = simulate(args)
    except Exception as e:
        print(f"{args.fmu}: simulation failed: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    columns = ["time"] + args.outputs
    json.dump({name: [finite_or_none(v) for v in result[name]] for name in columns},
              RESULT_OUT, allow_nan=False)
    RESULT_OUT.write("\n")
    RESULT_OUT.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
