#!/usr/bin/env python3
"""The docs' paths, beside md-dead-link-check's links (issue 39, item 5).

md-dead-link-check (run by .ci/run) checks every relative link and #anchor in every committed
Markdown file. This script checks what is not a link:
  - every `docs/results/...` path named anywhere in a committed Markdown file exists;
  - every `assets/experiments/...ron` config named in a command (a code span or a code block) exists;
  - every `--smoke` or `--quick` run of an example (or of `mapless benchmark`) that a doc or an
    example's header names is one that .ci/documented_commands.sh runs as written.
A `{a,b}` in a path is expanded, `*` is a glob, and a placeholder (`$CONFIG`, an all-capitals word
such as ABLATION or EXAMPLE) matches any name; a path cut by an ellipsis (…) is checked up to it.
Exit status 1, naming the file, the line and the path, if one does not exist.
"""
import glob
import itertools
import os
import re
import subprocess
import sys

from markdown_it import MarkdownIt

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from config_moves import moved  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PATH_CHARS = r"[A-Za-z0-9_./{},*$…+-]"
RESULTS_PATH = re.compile(r"(?<![\w/.])docs/results/" + PATH_CHARS + "*")
CONFIG_PATH = re.compile(r"(?<![\w/.])assets/experiments/" + PATH_CHARS + r"*?\.ron(?![\w])")


def committed_markdown():
    out = subprocess.run(["git", "ls-files", "*.md"], cwd=ROOT, check=True, capture_output=True, text=True)
    return [f for f in out.stdout.split("\n") if f]


def expand_braces(path):
    m = re.search(r"\{([^{}]*)\}", path)
    if not m:
        return [path]
    return list(itertools.chain.from_iterable(
        expand_braces(path[: m.start()] + alt + path[m.end():]) for alt in m.group(1).split(",")))


def to_glob(path):
    """A pattern for a path as the docs write it; None if nothing of it can be checked."""
    path = path.rstrip(".,;:")
    if "…" in path:
        path = path[: path.index("…")]
        path = path[: path.rfind("/") + 1] if "/" in path else ""
    parts = []
    for seg in path.split("/"):
        if "$" in seg:
            seg = re.sub(r"\$\{?[A-Za-z_]+\}?", "*", seg)
        seg = re.sub(r"\b[A-Z][A-Z_]{2,}\b", "*", seg)
        parts.append(seg)
    return "/".join(parts) or None


def exists(pattern):
    full = os.path.join(ROOT, pattern)
    if any(c in pattern for c in "*?["):
        return bool(glob.glob(full))
    return os.path.exists(full)


def code_texts(text):
    """(first line, text) of every code span and code block, by markdown-it-py."""
    md = MarkdownIt("commonmark").enable("table")
    for tok in md.parse(text):
        if tok.type in ("fence", "code_block"):
            yield tok.map[0] + 1, tok.content
        elif tok.type == "inline":
            for child in tok.children or []:
                if child.type == "code_inline":
                    yield tok.map[0] + 1, child.content


def patterns(match):
    """(path as written, glob) for each alternative of a matched path that can be checked."""
    for p in expand_braces(match.group(0)):
        g = to_glob(p)
        if g is not None:
            yield p, g


def demonstration_runs(text):
    """(target, flag) of every `--smoke` / `--quick` run of an example or `mapless benchmark` named in `text`."""
    names = [os.path.splitext(n)[0] for n in os.listdir(os.path.join(ROOT, "examples")) if n.endswith(".rs")]
    target = r"\b(" + "|".join(sorted(names, key=len, reverse=True)) + r"|benchmark)\b"
    for m in re.finditer(target + r"[^`\n|]*?(--smoke|--quick)\b", text):
        yield m.group(1), m.group(2)


def documented_runs():
    """The (target, flag) pairs that .ci/documented_commands.sh runs."""
    script = open(os.path.join(ROOT, ".ci", "documented_commands.sh"), encoding="utf-8").read()
    block = script[script.index("commands=("): script.index("\n)", script.index("commands=("))]
    return {pair for line in block.split("\n") if line.strip().startswith('"') for pair in demonstration_runs(line)}


def check_demonstrations(files):
    """Failures for demonstration runs named in `files` or in the examples' headers but not run by the script."""
    covered = documented_runs()
    sources = [(f, open(os.path.join(ROOT, f), encoding="utf-8").read()) for f in files if not f.startswith("docs/results/")]
    for n in sorted(os.listdir(os.path.join(ROOT, "examples"))):
        if n.endswith(".rs"):
            src = open(os.path.join(ROOT, "examples", n), encoding="utf-8").read()
            sources.append((f"examples/{n}", "\n".join(l if l.startswith("//!") else "" for l in src.split("\n"))))
    failures, seen = [], 0
    for f, text in sources:
        for lineno, line in enumerate(text.split("\n"), 1):
            for pair in demonstration_runs(line):
                seen += 1
                if pair not in covered:
                    failures.append(f"{f}:{lineno}: `{pair[0]} {pair[1]}` is not run by .ci/documented_commands.sh")
    return failures, seen


def check(files):
    failures = []
    n_results = n_configs = 0
    for f in files:
        text = open(os.path.join(ROOT, f), encoding="utf-8").read()
        for lineno, line in enumerate(text.split("\n"), 1):
            for m in RESULTS_PATH.finditer(line):
                for p, g in patterns(m):
                    n_results += 1
                    if not exists(g):
                        failures.append(f"{f}:{lineno}: no such path: {p}")
        for lineno, code in code_texts(text):
            for m in CONFIG_PATH.finditer(code):
                for p, g in patterns(m):
                    n_configs += 1
                    # a record of runs already made (docs/results/) may name a config's path from
                    # before the move into folders: it stays readable where the config now is
                    if not exists(g) and not (f.startswith("docs/results/") and exists(to_glob(moved(p)))):
                        failures.append(f"{f}:{lineno}: no such experiment config: {p}")
    return failures, n_results, n_configs


def main():
    files = sys.argv[1:] or committed_markdown()
    failures, n_results, n_configs = check(files)
    missing_runs, n_runs = check_demonstrations(files)
    failures += missing_runs
    for line in failures:
        print(line)
    print(f"check_docs: {len(files)} Markdown files, {n_results} docs/results paths, "
          f"{n_configs} config paths in commands, {n_runs} demonstration runs named, {len(failures)} missing")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
