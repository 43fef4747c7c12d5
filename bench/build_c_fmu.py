#!/usr/bin/env python3
"""Build the hand-written C FMU of bench/c_fmu/ into SpringDamperC.fmu.

Usage:
    python bench/build_c_fmu.py OUT_DIR

Compiles bench/c_fmu/spring_damper.c with
`gcc -O2 -shared -fPIC -fvisibility=hidden` against the FMI 2.0 headers that
fmpy ships (fmpy/c-code/; only the fmi2 functions are exported), then zips
bench/c_fmu/modelDescription.xml and the library, as
binaries/linux64/<modelIdentifier>.so, into OUT_DIR/SpringDamperC.fmu
(OUT_DIR is created if missing). Prints the FMU's absolute path. Works from
any working directory; needs gcc and fmpy (for its headers and to read the
modelIdentifier). Linux x86-64 only, the one platform the FMU is built for.
"""

import argparse
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

SOURCE_DIR = Path(__file__).resolve().parent / "c_fmu"
SOURCE = SOURCE_DIR / "spring_damper.c"
MODEL_DESCRIPTION = SOURCE_DIR / "modelDescription.xml"
FMU_NAME = "SpringDamperC.fmu"
PLATFORM = "linux64"


def fmi2_headers() -> Path:
    """The folder of fmpy's copy of fmi2Functions.h."""
    import fmpy

    headers = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (headers / "fmi2Functions.h").is_file():
        raise FileNotFoundError(f"no fmi2Functions.h in {headers} (fmpy {fmpy.__version__})")
    return headers


def build(out_dir: Path) -> Path:
    """Compile and package the FMU into out_dir; return its path."""
    from fmpy import read_model_description

    model_identifier = read_model_description(str(MODEL_DESCRIPTION)).coSimulation.modelIdentifier
    out_dir.mkdir(parents=True, exist_ok=True)
    fmu = out_dir / FMU_NAME
    with tempfile.TemporaryDirectory() as tmp:
        library = Path(tmp) / f"{model_identifier}.so"
        subprocess.run(["gcc", "-O2", "-shared", "-fPIC", "-fvisibility=hidden", "-Wall",
                        "-I", str(fmi2_headers()), str(SOURCE), "-o", str(library), "-lm"],
                       check=True)
        with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.write(MODEL_DESCRIPTION, "modelDescription.xml")
            archive.write(library, f"binaries/{PLATFORM}/{library.name}")
    return fmu


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out_dir", type=Path, help="where to write SpringDamperC.fmu")
    args = parser.parse_args()
    print(build(args.out_dir.resolve()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
