"""Copies figures of the tutorials into docs/tutorials/img/<script>/, where the pages show them.

Run from the repository root: ``python docs/tutorials/_page_figures.py`` (about a minute). Each
tutorial runs in a temporary folder, in the form given below; only figures that do not depend on a
trained agent are kept (the short training runs of tutorials 2, 3 and 5 learn nothing).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: script -> (short form?, figures to keep (None: all))
PAGES = {
    "01_ride_and_look.py": (False, None),
    "03_training.py": (True, ["curriculum_ranges.png"]),
    "04_evaluating_explaining.py": (True, None),
    "06_bicycle_model.py": (False, None),
}


def main() -> None:
    for script, (short, keep) in PAGES.items():
        with tempfile.TemporaryDirectory() as tmp:
            env = dict(os.environ, MPLBACKEND="Agg", OMP_NUM_THREADS="1")
            if short:
                env["WHIPPLE_RL_TUTORIAL_SHORT"] = "1"
            subprocess.run([sys.executable, str(HERE / script)], cwd=tmp, env=env, check=True,
                           stdout=subprocess.DEVNULL)
            src = next((Path(tmp) / "tutorial-output").iterdir())
            dst = HERE / "img" / Path(script).stem
            shutil.rmtree(dst, ignore_errors=True)
            for f in sorted(src.rglob("*.png")):
                name = f.relative_to(src).as_posix()
                if keep is None or name in keep:
                    (dst / name).parent.mkdir(parents=True, exist_ok=True)
                    shutil.copy(f, dst / name)
                    print(dst / name)


if __name__ == "__main__":
    main()
