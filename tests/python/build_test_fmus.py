#!/usr/bin/env python3
"""Build the test FMUs of tests/fmu/ with pythonfmu.

Usage:
    python build_test_fmus.py OUT_DIR

Builds every model in tests/fmu/ (today: spring_damper.py → SpringDamper.fmu)
into OUT_DIR (created if missing) and prints the path of each FMU, one a
line. Works from any working directory. Needs pythonfmu (see
harness/python/requirements.txt).

A pythonfmu FMU runs its model in the Python of the process that loads it
(fmpy's, in settle's fmpy worker), so that interpreter needs the model's
imports; these models use only the standard library and the copy of
pythonfmu that the builder puts into the FMU's resources.
"""

import argparse
import sys
from pathlib import Path

MODELS_DIR = Path(__file__).resolve().parent.parent / "fmu"
MODELS = ["spring_damper.py"]


def build(out_dir: Path) -> list:
    """Build all models into out_dir; return the FMUs' paths."""
    from pythonfmu import FmuBuilder

    out_dir.mkdir(parents=True, exist_ok=True)
    return [Path(FmuBuilder.build_FMU(MODELS_DIR / model, dest=out_dir)).resolve()
            for model in MODELS]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out_dir", type=Path, help="where to write the FMUs")
    args = parser.parse_args()
    for fmu in build(args.out_dir.resolve()):
        print(fmu)
    return 0


if __name__ == "__main__":
    sys.exit(main())
