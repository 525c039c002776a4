"""Create (or reuse) the clone's virtual environment ``.venv`` and install dem-static into it.

    python3 dem_static/setup_venv.py          # .venv with dem-static (editable)
    python3 dem_static/setup_venv.py test     # ... and the test extras ([test])

The README's two set-up commands run this with the system's ``python3`` and then use
``.venv/bin/...``: no package is installed into the system interpreter, so it works where the
interpreter is marked externally managed (PEP 668: Debian 12/13, Ubuntu 24.04), with pyenv,
conda or a distribution python alike. Standard library only (it runs before anything is
installed); run as a script, not imported.

Where ``venv`` cannot install pip itself (Debian or Ubuntu without the python3-venv package:
no ``ensurepip``), the environment is created without pip and pip is brought in by the system's
pip (``pip --python``, pip >= 22.3), or from the pip wheel that Debian's python3-pip-whl ships.
An install whose inputs (pyproject.toml, the extras, the interpreter) have not changed since
the last one is skipped, so the second command costs a second when the first has run.
"""

from __future__ import annotations

import glob
import hashlib
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
VENV = os.path.join(ROOT, ".venv")
PY = os.path.join(VENV, "bin", "python")
STAMP = os.path.join(VENV, ".dem-static-installed")


def fail(message):
    print(f"setup_venv: error: {message}", file=sys.stderr)
    sys.exit(2)


def run(cmd, **kw):
    return subprocess.run(cmd, **kw).returncode == 0


def has_pip():
    return run([PY, "-m", "pip", "--version"], stdout=subprocess.DEVNULL,
               stderr=subprocess.DEVNULL)


def make_venv():
    """The environment with a working pip; an existing one is reused."""
    if os.path.exists(PY) and has_pip():
        return
    if not run([sys.executable, "-m", "venv", VENV], stderr=subprocess.DEVNULL):
        if not run([sys.executable, "-m", "venv", "--without-pip", VENV]):
            fail(f"'{sys.executable} -m venv' cannot create {VENV}")
    if has_pip():
        return
    # no ensurepip: the system's pip installs pip into the environment, or Debian's wheel runs
    if run([sys.executable, "-m", "pip", "--python", PY, "install", "-q", "pip"]):
        return
    wheels = sorted(glob.glob("/usr/share/python-wheels/pip-*.whl"))
    if wheels and run([PY, os.path.join(wheels[-1], "pip"), "install", "-q", "pip"]):
        return
    fail("the virtual environment has no pip and none could be installed: install your "
         "distribution's venv package (Debian, Ubuntu: apt install python3-venv) and run again")


def main(argv):
    if sys.version_info < (3, 11):
        fail(f"Python >= 3.11 is needed, this is {sys.version.split()[0]} ({sys.executable})")
    extras = [a for a in argv if a]
    if any(not a.isidentifier() for a in extras):
        fail(f"extras must be names such as 'test', got {' '.join(extras)}")
    make_venv()
    target = ROOT + (f"[{','.join(extras)}]" if extras else "")
    with open(os.path.join(ROOT, "pyproject.toml"), "rb") as f:
        key = hashlib.sha256(f.read() + repr((extras, PY)).encode()).hexdigest()
    done = open(STAMP).read().split() if os.path.exists(STAMP) else []
    if key in done:
        return
    if not run([PY, "-m", "pip", "install", "-q", "-e", target]):
        fail(f"pip could not install {target} into {VENV} (its output is above)")
    with open(STAMP, "a") as f:
        f.write(key + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
