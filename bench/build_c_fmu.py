#!/usr/bin/env python3
"""Build a hand-written C FMU of bench/ into OUT_DIR/<name>.fmu.

Usage:
    python bench/build_c_fmu.py OUT_DIR [--fmu SpringDamperC|BouncingBallME|SpringDamper3]

The FMUs: SpringDamperC (bench/c_fmu/spring_damper.c, FMI 2.0
co-simulation, the default), BouncingBallME (bench/c_fmu_me/bouncing_ball.c,
FMI 2.0 model exchange) and SpringDamper3 (bench/c_fmu3/spring_damper3.c,
FMI 3.0 co-simulation). Compiles the source with
`gcc -O2 -shared -fPIC -fvisibility=hidden` against the FMI 2.0 and 3.0
headers that fmpy ships (fmpy/c-code/; only the fmi2 or fmi3 functions are
exported), then zips the modelDescription.xml beside it and the library, as
binaries/linux64/<modelIdentifier>.so (FMI 3.0:
binaries/x86_64-linux/<modelIdentifier>.so), into OUT_DIR/<name>.fmu
(OUT_DIR is created if missing). Prints the FMU's absolute path. Works from
any working directory; needs gcc and fmpy (for its headers and to read the
modelIdentifier). Linux x86-64 only, the one platform the FMUs are built for.
"""

import argparse
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

BENCH = Path(__file__).resolve().parent
# name -> its C source; its modelDescription.xml is in the same folder.
SOURCES = {
    "SpringDamperC": BENCH / "c_fmu" / "spring_damper.c",
    "BouncingBallME": BENCH / "c_fmu_me" / "bouncing_ball.c",
    "SpringDamper3": BENCH / "c_fmu3" / "spring_damper3.c",
}
# The binaries folder of this platform, by FMI version.
PLATFORMS = {"2.0": "linux64", "3.0": "x86_64-linux"}


def fmi_headers() -> Path:
    """The folder of fmpy's copy of fmi2Functions.h and fmi3Functions.h."""
    import fmpy

    headers = Path(fmpy.__file__).resolve().parent / "c-code"
    for header in ("fmi2Functions.h", "fmi3Functions.h"):
        if not (headers / header).is_file():
            raise FileNotFoundError(f"no {header} in {headers} (fmpy {fmpy.__version__})")
    return headers


def build(out_dir: Path, name: str) -> Path:
    """Compile and package the FMU `name` into out_dir; return its path."""
    from fmpy import read_model_description

    source = SOURCES[name]
    model_description = source.parent / "modelDescription.xml"
    md = read_model_description(str(model_description))
    model_identifier = (md.coSimulation or md.modelExchange).modelIdentifier
    out_dir.mkdir(parents=True, exist_ok=True)
    fmu = out_dir / f"{name}.fmu"
    with tempfile.TemporaryDirectory() as tmp:
        library = Path(tmp) / f"{model_identifier}.so"
        subprocess.run(["gcc", "-O2", "-shared", "-fPIC", "-fvisibility=hidden", "-Wall",
                        "-I", str(fmi_headers()), str(source), "-o", str(library), "-lm"],
                       check=True)
        with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.write(model_description, "modelDescription.xml")
            archive.write(library, f"binaries/{PLATFORMS[md.fmiVersion]}/{library.name}")
    return fmu


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out_dir", type=Path, help="where to write the FMU")
    parser.add_argument("--fmu", choices=sorted(SOURCES), default="SpringDamperC")
    args = parser.parse_args()
    print(build(args.out_dir.resolve(), args.fmu))
    return 0


if __name__ == "__main__":
    sys.exit(main())
