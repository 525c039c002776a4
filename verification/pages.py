"""The numbers quoted in README.md and docs/*.md, written from the results files.

    python -m verification.pages            # list the markers whose text is stale (exit 1 if any)
    python -m verification.pages --write    # rewrite the pages from verification/results/

A page quotes a measured number through a marker, so that the figure on the page is the one in
its results file and a rerun of the study changes both:

- ``<!--num FILE KEY FMT-->VALUE<!--/num-->``: FILE a JSON file under verification/results/,
  KEY a dotted path into it (list indices as numbers: ``rows.3.err``), FMT a format spec
  (``.3g``, ``+.3f``, ``,d``: thousands separated by a space, as the pages write them) or a
  template with one ``{}`` field (``{:.2f} %``; ``{:.2%}`` for a fraction as a percentage).
- ``<!--include FILE-->`` ... ``<!--/include-->``: the lines between are FILE's text (a table a
  study writes as markdown; a file that is not ``.md`` is shown as a ```` ```text ```` block);
  ``FILE#N`` takes only the file's N-th ``## `` section (1 for the first).

``tests/test_docs_numbers.py`` fails when a marker's text is not what its file gives, when a marker
names a missing file or key, and when a page (all but :data:`EXEMPT`) quotes a measurement (a
number with %, s, GB, MB, kB or x, outside code and included results) without a marker.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "verification" / "results"

NUM = re.compile(r"<!--num (\S+) (\S+) (.*?)-->(.*?)<!--/num-->", re.S)
INCLUDE = re.compile(r"(<!--include (\S+?)(?:#(\d+))?-->\n)(.*?)(<!--/include-->)", re.S)
# a figure with a unit of measurement: what goes stale when the code changes
MEASUREMENT = re.compile(r"(?<![\w.])[-+−]?\d[\d ]*(?:\.\d+)?(?:e[-+]?\d+)?\s?"
                         r"(?:%|s\b|ms\b|GB\b|MB\b|kB\b|×(?!\s?\d))")
# every page's measurements come through markers, but for docs/bad-inputs.md: its rows are the
# program's own messages, written and checked by tests/test_bad_inputs.py
EXEMPT = {"docs/bad-inputs.md"}


class PageError(ValueError):
    """A marker that cannot be filled: missing file, key, or a bad format."""


def pages():
    """The pages that may carry markers: README.md and docs/*.md."""
    return [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))


def lookup(file, key):
    """The value at the dotted ``key`` of the JSON results ``file``."""
    path = RESULTS / file
    if not path.exists():
        raise PageError(f"no results file verification/results/{file}")
    value = json.loads(path.read_text())
    for part in key.split("."):
        try:
            value = value[int(part)] if isinstance(value, list) else value[part]
        except (KeyError, IndexError, ValueError, TypeError):
            raise PageError(f"{file}: no key {key!r} (at {part!r})") from None
    return value


def render(value, fmt):
    """``value`` as the page writes it (see the module docstring for ``fmt``)."""
    try:
        text = fmt.format(value) if "{" in fmt else format(value, fmt)
    except (ValueError, TypeError) as err:
        raise PageError(f"format {fmt!r} does not fit {value!r}: {err}") from None
    if "," in fmt:
        text = text.replace(",", " ")
    return text


def fill(text):
    """The page ``text`` with every marker rewritten from the results files."""
    def num(m):
        file, key, fmt, _ = m.groups()
        return f"<!--num {file} {key} {fmt}-->{render(lookup(file, key), fmt.strip())}<!--/num-->"

    def include(m):
        head, file, section, _, tail = m.groups()
        path = RESULTS / file
        if not path.exists():
            raise PageError(f"no results file verification/results/{file}")
        body = path.read_text()
        if section:
            parts = re.split(r"(?m)^(?=## )", body)
            if int(section) >= len(parts):
                raise PageError(f"{file} has no section {section}")
            body = parts[int(section)]
        body += "" if body.endswith("\n") else "\n"
        if path.suffix != ".md":                      # plain text: shown as a code block
            body = "```text\n" + body + "```\n"
        return head + body + tail

    return INCLUDE.sub(include, NUM.sub(num, text))


def unmarked(text):
    """Measurements quoted outside markers, included results and code: [(line number, text)]."""
    out, code, included = [], False, False
    for k, line in enumerate(text.splitlines(), 1):
        if line.startswith("<!--include "):
            included = True
        if included:
            included = not line.startswith("<!--/include-->")
            continue
        if line.lstrip().startswith("```"):
            code = not code
            continue
        if code:
            continue
        bare = re.sub(r"`[^`]*`", "", NUM.sub("", line))
        bare = re.sub(r"<!--.*?-->", "", bare)
        out += [(k, m.group(0).strip()) for m in MEASUREMENT.finditer(bare)]
    return out


def problems():
    """Every stale or broken marker and unmarked measurement: ['page:line: what']."""
    found = []
    for page in pages():
        text = page.read_text()
        name = page.relative_to(ROOT)
        try:
            new = fill(text)
        except PageError as err:
            found.append(f"{name}: {err}")
            continue
        if new != text:
            old_lines, new_lines = text.splitlines(), new.splitlines()
            bad = [k + 1 for k, (a, b) in enumerate(zip(old_lines, new_lines)) if a != b]
            found.append(f"{name}:{bad[0] if bad else 1}: quotes a number that is not its "
                         "results file's (python -m verification.pages --write)")
        if str(name) not in EXEMPT:
            found += [f"{name}:{k}: '{t}' is not written through a marker"
                      for k, t in unmarked(text)]
    return found


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m verification.pages",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--write", action="store_true",
                        help="rewrite the pages' markers from verification/results/")
    args = parser.parse_args(argv)
    if args.write:
        for page in pages():
            text = page.read_text()
            try:
                new = fill(text)
            except PageError as err:
                print(f"{page.relative_to(ROOT)}: {err}", file=sys.stderr)
                return 2
            if new != text:
                page.write_text(new)
                print(f"rewrote {page.relative_to(ROOT)}")
    found = problems()
    for line in found:
        print(line)
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
