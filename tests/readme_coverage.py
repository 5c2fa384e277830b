#!/usr/bin/env python3
"""Which figures of README.md no test holds to what the code prints.

The tests that check the README (tests/it/docs.rs, readme_demo.rs, readme_tune.rs,
readme_bench.rs, and the tests that print figures the README gives) append every README
text they matched to the file named by SCFUSE_README_LOG. This script reads that log and
lists, section by section, the decimal figures of the README's prose and tables (not its
shell blocks) that no logged text covers:

    SCFUSE_README_LOG=/tmp/readme.log cargo test --workspace
    python3 tests/readme_coverage.py /tmp/readme.log
    python3 tests/readme_coverage.py /tmp/readme.log ARCHITECTURE.md

The same log holds what the tests matched in ARCHITECTURE.md; the second argument names
the document to read (README.md by default).

The performance section's timings are measured, not computed, so they are counted apart.
A figure listed is one a change could move without a test noticing; the README then needs
a test, or the figure a command whose output a test reads.
"""

import re
import sys


def one_line(text):
    """The text with every run of blanks made one space, and for each character of it the
    README line it came from (1-based)."""
    out, lines, line, blank = [], [], 1, True
    for ch in text:
        if ch.isspace():
            if not blank and out:
                out.append(" ")
                lines.append(line)
            blank = True
            if ch == "\n":
                line += 1
            continue
        blank = False
        out.append(ch)
        lines.append(line)
    if out and out[-1] == " ":
        out.pop()
        lines.pop()
    return "".join(out), lines


def main():
    log = sys.argv[1] if len(sys.argv) > 1 else "/tmp/readme.log"
    document = sys.argv[2] if len(sys.argv) > 2 else "README.md"
    readme = open(document, encoding="utf-8").read()
    flat, line_of = one_line(readme)
    covered = bytearray(len(flat))
    said = set(l.rstrip("\n") for l in open(log, encoding="utf-8") if l.strip())
    for s in said:
        start = flat.find(s)
        while start >= 0:
            covered[start : start + len(s)] = b"\x01" * len(s)
            start = flat.find(s, start + 1)
    # README lines inside shell blocks, and each line's section.
    in_block, section, sections, code = False, "", {}, set()
    for n, text in enumerate(readme.splitlines(), 1):
        if text.startswith("```"):
            in_block = not in_block
            code.add(n)
            continue
        if in_block:
            code.add(n)
        elif text.startswith("#"):
            section = text.lstrip("#").strip()
        sections[n] = section
    uncovered, total, timed = {}, 0, 0
    for m in re.finditer(r"(?<![\w.])[−+-]?\d[\d,]*\.\d+(?![\w.])", flat):
        line = line_of[m.start()]
        # A section of SPEC or the paper (§7.3), or a part of an address, is no figure.
        before = flat[max(0, m.start() - 2) : m.start()]
        if line in code or "§" in before or before.endswith("/"):
            continue
        sec = sections.get(line, "")
        if sec.startswith("Performance") or sec in PERFORMANCE:
            timed += 1
            continue
        total += 1
        if not all(covered[m.start() : m.end()]):
            ctx = flat[max(0, m.start() - 50) : m.end() + 30]
            uncovered.setdefault(sec, []).append((line, m.group(), ctx))
    missing = sum(len(v) for v in uncovered.values())
    print(f"{total - missing} of {total} decimal figures held by a test ({timed} timings of the performance section not counted)")
    for sec, figs in uncovered.items():
        print(f"\n## {sec} ({len(figs)})")
        for line, fig, ctx in figs:
            print(f"  {line}: {fig}   …{ctx}…")


PERFORMANCE = {
    "Against numpy",
    "The target, and why it is not met",
    "Measuring it yourself",
    "Memory and scaling",
    "Real time",
    "The pipeline alone",
    "`scfuse demo`",
}

if __name__ == "__main__":
    try:
        main()
    except BrokenPipeError:
        # Read through `head`: the rest is not wanted.
        sys.stderr.close()
