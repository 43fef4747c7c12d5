#!/usr/bin/env python3
"""What one co-simulation step of an FMU costs, settle's backends side by side.

Usage:
    python bench/fmu_step_cost.py [--steps N] [--scenario-bin PATH] [--json]
    python bench/fmu_step_cost.py FMU --input NAME[=VALUE] --output NAME[,NAME...]
                                  [--steps N] [--scenario-bin PATH] [--json]

With no FMU, the suite: two FMUs in temporary files (removed afterwards),
  - settle's own flexible-joint plant, exported with
    `PATH fmu export scenarios/pd_step_flexible_joint.toml`
    (input tau[0], outputs q[0], qd[0], theta[0], thetad[0]): a model whose
    own Rk84 step (0.14 µs when it took RK46-NL's six evaluations) outweighs the native host's overhead;
  - SpringDamperC, the hand-written C FMU of bench/c_fmu/ built by
    bench/build_c_fmu.py (input force, outputs x, v): a model that costs next
    to nothing, so what is measured is the host.
With an FMU, that one FMU, its input held at VALUE (0 if not given).

Per FMU:
(a) The reference: a bare in-process Python loop on fmpy's FMU2Slave,
    instantiated and initialized with its start values, then N times
    `setReal([input], [value])`, `doStep(t, h)`, `getReal(outputs)` with
    h = 1 ms; microseconds per step, best of 3 repetitions of N steps.
(b) settle's own measurement of each backend, best of 3 runs of
        PATH fmu bench FMU --backend fmpy|native --input NAME=VALUE --output NAMES --steps N --json
    each printing one JSON object {"backend", "steps", "us_per_step"} (the
    mean over N steps after up to 10000 untimed ones); the fmpy backend's
    worker runs on this script's Python (--python), so both sides use the
    same interpreter and fmpy. The binary reports whole nanoseconds, a few
    per cent of a trivial FMU's native step.

PATH is --scenario-bin, by default target/release/scenario in the repository
if it exists. The suite needs it; a single FMU without it gets only (a).

Prints one table, a row per FMU: µs/step of the bare loop and of each
backend, each backend's ratio to the bare loop and whether it meets its
target: the fmpy worker backend as fmpy/bare (target <= 2.5), the native
backend as bare/native (target >= 100). --json prints one JSON object
instead, {"fmus": [result, ...]} with a result per FMU:
    {"fmu", "steps", "bare_us_per_step",
     "backends": {"fmpy": {"us_per_step", "ratio", "ratio_is", "target", "met"} or {"error"}, ...}}
(when the bare loop fails, "bare_us_per_step" is null, "backends" empty and
"error" says why).

The suite also times a model-exchange FMU, BouncingBallME (bench/c_fmu_me/,
built by bench/build_c_fmu.py), whose states settle integrates: the native
backend's `fmu bench` (one RK4 step and the event checks a step) against
`fmpy.simulate_fmu` of the same FMU over the same steps (stop time N·h,
output interval h, its default solver CVode), µs per step, best of 3, and
the ratio simulate_fmu/native against its target (>= 50). It is printed
below the table, and in the JSON as "model_exchange":
{"fmu", "steps", "simulate_fmu_us_per_step", "native_us_per_step", "ratio",
"target", "met"} (or {"fmu", "error"}).

And it times the native host of FMI 3.0 against that of FMI 2.0 on the same
model: SpringDamper3 (bench/c_fmu3/, FMI 3.0, its step the same Euler step
of the same equations as SpringDamperC's) against SpringDamperC, both
through the native backend's `fmu bench` with input force and outputs x, v,
µs per step, best of 3 each, and the ratio FMI 3.0/FMI 2.0 against its
target (<= 2). Printed below the table, in the JSON as "fmi3":
{"fmu", "steps", "fmi3_us_per_step", "fmi2_us_per_step", "ratio", "target",
"met"} (or {"fmu", "error"}).

Nothing is pinned to a CPU here: settle pins its own thread and its fmpy
worker to one CPU (see harness/src/fmu/affinity.rs), and a script-wide
affinity, inherited by the scenario binary, would take away the CPUs it
spreads its workers over. The bare loop is one thread, which measured the
same pinned and unpinned.

Exit status: 0 when every measurement ran (whether or not it met its target),
1 when one failed (or the suite's FMUs could not be made), 2 for bad
command-line arguments. Needs fmpy (and gcc for the suite). Whatever an FMU
prints to stdout goes to stderr.
"""

import os
import sys

# Keep the real stdout for the table; an FMU's prints go to stderr.
RESULT_OUT = os.fdopen(os.dup(1), "w")
os.dup2(2, 1)

import argparse  # noqa: E402
import json  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

from build_c_fmu import build as build_c_fmu  # noqa: E402

REPO_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SCENARIO_BIN = REPO_ROOT / "target" / "release" / "scenario"
JOINT_SCENARIO = REPO_ROOT / "scenarios" / "pd_step_flexible_joint.toml"
STEP_S = 1e-3
REPETITIONS = 3
# backend: (how its ratio is formed, target, whether higher is better)
TARGETS = {"fmpy": ("fmpy/bare", 2.5, False), "native": ("bare/native", 100.0, True)}


@dataclass(frozen=True)
class Case:
    """One FMU to measure: what to call it, where it is, what a step exchanges."""

    label: str
    fmu: Path
    input_name: str
    input_value: float
    outputs: list


def parse_args(argv):
    """The command line; a single-FMU run gets args.case, the suite None."""
    parser = argparse.ArgumentParser(
        description="Per-step cost of an FMU in settle's backends (with no FMU: the suite).")
    parser.add_argument("fmu", nargs="?", type=Path, help="the .fmu file; the suite if omitted")
    parser.add_argument("--input", metavar="NAME[=VALUE]",
                        help="the Real input set every step, held at VALUE (default 0)")
    parser.add_argument("--output", metavar="NAME[,NAME...]",
                        help="the Real outputs read every step")
    parser.add_argument("--steps", type=int, default=100_000,
                        help="steps per repetition (default 100000)")
    parser.add_argument("--scenario-bin", type=Path,
                        default=DEFAULT_SCENARIO_BIN if DEFAULT_SCENARIO_BIN.exists() else None,
                        help="settle's scenario binary, for its backends "
                             f"(default {DEFAULT_SCENARIO_BIN} if it exists)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error("--steps must be >= 1")
    if args.fmu is None:
        if args.input or args.output:
            parser.error("--input and --output go with an FMU; the suite has its own")
        if args.scenario_bin is None:
            parser.error(f"the suite needs the scenario binary: no {DEFAULT_SCENARIO_BIN} "
                         "(build it with `cargo build --release`) and no --scenario-bin")
        args.case = None
        return args
    if not args.input or not args.output:
        parser.error("with an FMU, --input and --output are required")
    name, _, value = args.input.partition("=")
    outputs = [o for o in args.output.split(",") if o]
    try:
        input_value = float(value) if value else 0.0
    except ValueError:
        parser.error(f"--input {args.input}: not a number")
    if not name or not outputs:
        parser.error("--input and --output must name variables")
    args.case = Case(str(args.fmu), args.fmu.resolve(), name, input_value, outputs)
    return args


def suite(scenario_bin: Path, tmp: Path) -> list:
    """The suite's two FMUs, made in tmp."""
    joint = tmp / "joint.fmu"
    run_checked([str(scenario_bin), "fmu", "export", str(JOINT_SCENARIO), "--out", str(joint)])
    spring = build_c_fmu(tmp, "SpringDamperC")
    return [
        Case("settle flexible joint", joint, "tau[0]", 0.0, ["q[0]", "qd[0]", "theta[0]", "thetad[0]"]),
        Case("SpringDamperC (C)", spring, "force", 0.0, ["x", "v"]),
    ]


def run_checked(command: list) -> str:
    """Runs command from the repository root and returns its stdout; raises
    RuntimeError with the tail of its stderr if it fails."""
    done = subprocess.run(command, capture_output=True, text=True, cwd=REPO_ROOT)
    if done.returncode != 0:
        tail = " | ".join(done.stderr.strip().splitlines()[-5:])
        raise RuntimeError(f"{Path(command[0]).name} {command[1]} {command[2]}: "
                           f"exit status {done.returncode}: {tail}")
    return done.stdout


def bare_loop_us(case: Case, steps: int) -> float:
    """µs per step of the bare fmpy loop, best of REPETITIONS."""
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    md = fmpy.read_model_description(str(case.fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    missing = [name for name in [case.input_name] + case.outputs if name not in vr]
    if missing:
        raise ValueError(f"the FMU has no variables named {', '.join(missing)}")
    in_vr, out_vrs, in_values = [vr[case.input_name]], [vr[n] for n in case.outputs], [case.input_value]
    unzip_dir = fmpy.extract(str(case.fmu))
    try:
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip_dir,
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
        fmu.instantiate()
        try:
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            best, t = float("inf"), 0.0
            for _ in range(REPETITIONS):
                start = time.perf_counter()
                for _ in range(steps):
                    fmu.setReal(in_vr, in_values)
                    fmu.doStep(t, STEP_S)
                    fmu.getReal(out_vrs)
                    t += STEP_S
                best = min(best, time.perf_counter() - start)
            fmu.terminate()
        finally:
            fmu.freeInstance()
    finally:
        shutil.rmtree(unzip_dir, ignore_errors=True)
    return best / steps * 1e6


def scenario_bench_us(scenario_bin: Path, case: Case, backend: str, steps: int) -> float:
    """The scenario binary's µs per step of one backend, best of REPETITIONS
    runs (a native run of 100000 steps lasts a few ms, so one preemption
    can double it)."""
    command = [str(scenario_bin), "fmu", "bench", str(case.fmu), "--backend", backend,
               "--input", f"{case.input_name}={case.input_value!r}",
               "--output", ",".join(case.outputs), "--steps", str(steps), "--json"]
    if backend == "fmpy":
        command += ["--python", sys.executable]
    return min(float(json.loads(run_checked(command))["us_per_step"])
               for _ in range(REPETITIONS))


def rate(backend: str, us_per_step: float, bare_us: float) -> dict:
    """A backend's ratio to the bare loop and whether it meets its target."""
    formula, target, higher_is_better = TARGETS[backend]
    ratio = bare_us / us_per_step if higher_is_better else us_per_step / bare_us
    met = ratio >= target if higher_is_better else ratio <= target
    return {"us_per_step": us_per_step, "ratio": ratio, "ratio_is": formula,
            "target": f"{'>=' if higher_is_better else '<='} {target:g}", "met": met}


def measure(case: Case, steps: int, scenario_bin) -> dict:
    """One FMU's result: the bare loop, then each backend if there is a binary."""
    result = {"fmu": case.label, "steps": steps, "bare_us_per_step": None, "backends": {}}
    try:
        result["bare_us_per_step"] = bare_us = bare_loop_us(case, steps)
    except Exception as e:
        result["error"] = f"the bare loop failed: {type(e).__name__}: {e}"
        return result
    if scenario_bin is not None:
        for backend in TARGETS:
            try:
                us = scenario_bench_us(scenario_bin, case, backend, steps)
                result["backends"][backend] = rate(backend, us, bare_us)
            except Exception as e:
                result["backends"][backend] = {"error": f"{type(e).__name__}: {e}"}
    return result


ME_TARGET = 50.0


def model_exchange(scenario_bin: Path, tmp: Path, steps: int) -> dict:
    """The model-exchange FMU's native step against fmpy.simulate_fmu's."""
    import fmpy

    label = "BouncingBallME (C, model exchange)"
    try:
        fmu = build_c_fmu(tmp, "BouncingBallME")
        fmpy_us = float("inf")
        for _ in range(REPETITIONS):
            start = time.perf_counter()
            fmpy.simulate_fmu(str(fmu), stop_time=steps * STEP_S, output_interval=STEP_S,
                              output=["h", "v"])
            fmpy_us = min(fmpy_us, (time.perf_counter() - start) / steps * 1e6)
        command = [str(scenario_bin), "fmu", "bench", str(fmu), "--backend", "native",
                   "--output", "h,v", "--steps", str(steps), "--json"]
        native_us = min(float(json.loads(run_checked(command))["us_per_step"])
                        for _ in range(REPETITIONS))
    except Exception as e:
        return {"fmu": label, "error": f"{type(e).__name__}: {e}"}
    ratio = fmpy_us / native_us
    return {"fmu": label, "steps": steps, "simulate_fmu_us_per_step": fmpy_us,
            "native_us_per_step": native_us, "ratio": ratio,
            "target": f">= {ME_TARGET:g}", "met": ratio >= ME_TARGET}


FMI3_TARGET = 2.0


def fmi3_overhead(scenario_bin: Path, tmp: Path, steps: int) -> dict:
    """The native FMI 3.0 host's step against the FMI 2.0 one's, on the same model."""
    label = "SpringDamper3 (C, FMI 3.0) vs SpringDamperC (FMI 2.0), native"
    try:
        us = {}
        for name in ("SpringDamper3", "SpringDamperC"):
            case = Case(name, build_c_fmu(tmp, name), "force", 0.0, ["x", "v"])
            us[name] = scenario_bench_us(scenario_bin, case, "native", steps)
    except Exception as e:
        return {"fmu": label, "error": f"{type(e).__name__}: {e}"}
    ratio = us["SpringDamper3"] / us["SpringDamperC"]
    return {"fmu": label, "steps": steps, "fmi3_us_per_step": us["SpringDamper3"],
            "fmi2_us_per_step": us["SpringDamperC"], "ratio": ratio,
            "target": f"<= {FMI3_TARGET:g}", "met": ratio <= FMI3_TARGET}


def fmi3_line(result: dict) -> str:
    """The FMI 3.0 host result as a line under the table."""
    return comparison_line(result, "FMI 3.0", "fmi3_us_per_step", "FMI 2.0", "fmi2_us_per_step",
                           f"FMI 3.0/FMI 2.0 {result.get('ratio', 0):.2f} (<= {FMI3_TARGET:g})")


def model_exchange_line(result: dict) -> str:
    """The model-exchange result as a line under the table."""
    return comparison_line(result, "simulate_fmu", "simulate_fmu_us_per_step", "native",
                           "native_us_per_step",
                           f"simulate_fmu/native {result.get('ratio', 0):.1f} (>= {ME_TARGET:g})")


def comparison_line(result: dict, first: str, first_key: str, second: str, second_key: str,
                    ratio: str) -> str:
    """Two step costs, their ratio against its target and whether it is met."""
    if "error" in result:
        return f"{result['fmu']}: {result['error']}"
    return (f"{result['fmu']}: {first} {result[first_key]:.3f} µs/step, "
            f"{second} {result[second_key]:.3f} µs/step, {ratio} "
            f"{'met' if result['met'] else 'MISSED'}")


def failures(result: dict) -> list:
    """What failed in one FMU's result, as lines."""
    lines = [f"{result['fmu']}: {result['error']}"] if "error" in result else []
    lines += [f"{result['fmu']}: {backend}: {r['error']}"
              for backend, r in result["backends"].items() if "error" in r]
    return lines


def table(results: list) -> str:
    """The results as a table, a row per FMU, failures listed below it."""
    def backend_cells(result, backend):
        r = result["backends"].get(backend)
        if r is None:
            return ["failed" if "error" in result else "not run", ""]
        if "error" in r:
            return ["failed", ""]
        return [f"{r['us_per_step']:.3f}", f"{r['ratio']:.2f} {'met' if r['met'] else 'MISSED'}"]

    header = ["FMU", "bare µs/step"]
    for backend, (formula, target, higher_is_better) in TARGETS.items():
        header += [f"{backend} µs/step", f"{formula} ({'>=' if higher_is_better else '<='} {target:g})"]
    rows = [header]
    for result in results:
        bare = result["bare_us_per_step"]
        row = [result["fmu"], "failed" if bare is None else f"{bare:.3f}"]
        for backend in TARGETS:
            row += backend_cells(result, backend)
        rows.append(row)
    widths = [max(len(row[i]) for row in rows) for i in range(len(header))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip() for row in rows]
    return "\n".join(lines + [line for result in results for line in failures(result)])


def main(argv) -> int:
    args = parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="settle-fmu-bench-") as tmp:
        if args.case is None:
            try:
                cases = suite(args.scenario_bin, Path(tmp))
            except Exception as e:
                print(f"cannot make the suite's FMUs: {type(e).__name__}: {e}", file=sys.stderr)
                return 1
        else:
            cases = [args.case]
        results = [measure(case, args.steps, args.scenario_bin) for case in cases]
        suite_only = args.case is None
        exchange = model_exchange(args.scenario_bin, Path(tmp), args.steps) if suite_only else None
        fmi3 = fmi3_overhead(args.scenario_bin, Path(tmp), args.steps) if suite_only else None
    if args.json:
        out = {"fmus": results} | ({"model_exchange": exchange, "fmi3": fmi3} if suite_only else {})
        RESULT_OUT.write(json.dumps(out) + "\n")
    else:
        lines = [table(results)]
        if suite_only:
            lines += [model_exchange_line(exchange), fmi3_line(fmi3)]
        RESULT_OUT.write("\n".join(lines) + "\n")
    RESULT_OUT.flush()
    failed = (any(failures(result) for result in results)
              or any(extra and "error" in extra for extra in (exchange, fmi3)))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
