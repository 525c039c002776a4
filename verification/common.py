"""What the studies and benchmarks share: where results go, and the growth-exponent fit."""

from __future__ import annotations

from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results"


def fit_exponent(ns, values, n_min=0):
    """Least-squares slope of log value against log N over the points with N >= n_min and a
    positive value (None with fewer than two such points)."""
    pts = np.array([(n, v) for n, v in zip(ns, values) if n >= n_min and v and v > 0], float)
    if len(pts) < 2:
        return None
    x, y = np.log(pts).T
    return float(np.polyfit(x, y, 1)[0])


def parser(doc: str, write: str | None = None, **kw):
    """The study's argument parser: the module doc as its description and, with ``write``
    (what the study writes), the ``--write`` flag (without it a study prints and writes
    nothing tracked)."""
    import argparse

    ap = argparse.ArgumentParser(description=doc,
                                 formatter_class=argparse.RawDescriptionHelpFormatter, **kw)
    if write:
        ap.add_argument("--write", action="store_true",
                        help=f"write {write} (without it: print only, nothing written)")
    return ap


def save(path, text: str, write: bool) -> bool:
    """Write ``text`` to ``path`` when ``write`` (creating its folder); otherwise say, on one
    line, that it was not written. True when written."""
    path = Path(path)
    if not write:
        print(f"not written: {path} (pass --write to write it)")
        return False
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    print(f"wrote {path}")
    return True


def require(*modules: str, study: str, what: str = "") -> None:
    """Stop with one line on stderr and exit status 2 when an optional module is not
    installed (found without importing it)."""
    import importlib.util
    import sys

    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        print(f"{study}: needs {' and '.join(missing)}{what}, not installed "
              f"(pip install {' '.join(missing)})", file=sys.stderr)
        raise SystemExit(2)


def add_out(ap, what: str) -> None:
    """``--write`` (write ``what`` into verification/results/) and ``--out DIR`` (into DIR
    instead; implies writing there)."""
    ap.add_argument("--write", action="store_true",
                    help=f"write {what} into verification/results/ (without it: nothing "
                         "tracked is written)")
    ap.add_argument("--out", type=Path, default=None,
                    help="write into this directory instead (implies --write)")


def out_dir(args, name: str) -> Path:
    """Where a study that writes several files writes: ``--out``, else verification/results/
    with ``--write``, else a fresh temporary directory (printed; nothing tracked)."""
    import tempfile

    if args.out:
        out = Path(args.out)
    elif args.write:
        out = RESULTS
    else:
        out = Path(tempfile.mkdtemp(prefix=f"dem-static-{name}-"))
        print(f"writing into {out} (untracked; --write writes verification/results/)")
    out.mkdir(parents=True, exist_ok=True)
    return out
