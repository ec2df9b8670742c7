#!/usr/bin/env python3
"""The numbers of the results pages, checked against their sources (issue 39, item 6).

(a) The old journal: docs/RESULTS.md and docs/PROTOCOL.md as they were before issue 39 (read from
    git at OLD_RESULTS / OLD_PROTOCOL) were moved section by section into docs/studies/. Every
    section must be on a study page verbatim, relative link targets aside (they were re-pointed for
    the new location) and the declared CORRECTIONS applied; and every number of the old RESULTS.md
    must be on the page that holds its section, as often as in the section.
(b) The answer page, docs/RESULTS.md: every number in a table row, paragraph or list item must
    appear in a file that block cites (a study page, a committed table or CSV); a block that cites
    nothing is checked against what its section cites.
(c) The corrections are recomputed from the committed ledger they cite.
Exit status 1, naming the file, the line and the number, on any failure.
"""
import collections
import csv
import os
import re
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from config_moves import moved  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OLD_RESULTS = "f8ba252"   # the last commit of docs/RESULTS.md as a journal
OLD_PROTOCOL = "099f656"  # the last commit of docs/PROTOCOL.md with the registrations in it
STUDIES = "docs/studies"
ANSWER = "docs/RESULTS.md"
# Ledgers of runs still in progress: blind until every run is in, so never read as a source here.
BLIND = set()

# (study page, old text, new text): sentences found wrong and corrected, each with a note on the page.
CORRECTIONS = [
    ("docs/studies/protocol_v3.md",
     "a policy that solves T-MAP 1 v2 (all 20 ER\n  runs at 99–100 %) reaches",
     "a policy that solves T-MAP 1 v2 (all 20 ER\n  runs at 97–100 % at 200k, 19 of them at 99–100 %; *corrected on 2026-12-24, issue 39: this said\n"
     "  \"all 20 ER runs at 99–100 %\", but seed 1019 is at 97 %*) reaches"),
    ("docs/studies/cost_to_go.md",
     "  Every shaped arm, the cost-to-go included, leaves a few runs hovering (2 of 20), so R is\n  meaningless there",
     "  Every arm with a learned potential, the cost-to-go included, leaves a few runs hovering (the\n"
     "  frozen MN 3 of 20, the random MN and the cost-to-go 2, the fine-tuned MN 1; *corrected on\n"
     "  2026-12-24, issue 39: this said \"every shaped arm … 2 of 20\"*), so R is\n  meaningless there"),
]

NUMBER = re.compile(r"(?<![\w.])\d+(?:\.\d+)?(?:e[-−]?\d+)?(?![\w])")
LINK_TARGET = re.compile(r"\]\(([^)\s]+)\)")
HEADING = re.compile(r"^(#{1,6}) ")
failures = []


def git_show(rev, path):
    try:
        return subprocess.run(["git", "show", f"{rev}:{path}"], cwd=ROOT, check=True,
                              capture_output=True, text=True).stdout
    except subprocess.CalledProcessError as e:
        sys.exit(f"check_numbers: cannot read {path} at {rev} (a shallow clone?): {e.stderr.strip()}")


def mask_links(text):
    """Link targets masked (re-pointed on the move to study pages), config paths as after the move."""
    return moved(LINK_TARGET.sub("](…)", text))


def numbers(text):
    return NUMBER.findall(mask_links(text))


def sections(text, keep_intro):
    """Split at level-1/2 headings outside code fences: [(first line, text)]."""
    lines = text.split("\n")
    starts, fence = [0] if keep_intro else [], False
    for i, line in enumerate(lines):
        if line.lstrip().startswith("```"):
            fence = not fence
        m = HEADING.match(line)
        if not fence and m and len(m.group(1)) <= 2 and i not in starts:
            starts.append(i)
    if not keep_intro:
        starts = starts[1:]  # PROTOCOL.md's title and intro stay in the index
    out = []
    for k, s in enumerate(starts):
        e = starts[k + 1] if k + 1 < len(starts) else len(lines)
        out.append((s + 1, "\n".join(lines[s:e]).rstrip("\n")))
    return out


def study_pages():
    return {os.path.join(STUDIES, f): open(os.path.join(ROOT, STUDIES, f), encoding="utf-8").read()
            for f in sorted(os.listdir(os.path.join(ROOT, STUDIES))) if f.endswith(".md")}


def first_difference(section, page):
    """The first line of a section that its page changed, found from the section's heading."""
    head = section.split("\n")[0]
    pl = page.split("\n")
    if head not in pl:
        return "its heading is on no study page: " + head
    i = pl.index(head)
    for k, line in enumerate(section.split("\n")):
        if i + k >= len(pl) or pl[i + k] != line:
            got = pl[i + k] if i + k < len(pl) else "(end of page)"
            lost = collections.Counter(numbers(line)) - collections.Counter(numbers(got))
            what = f" (number {', '.join(lost)} changed or missing)" if lost else ""
            return f"line {k + 1} of the section differs{what}:\n    was: {line}\n    is:  {got}"
    return "?"


def check_moved(pages):
    masked = {p: mask_links(t) for p, t in pages.items()}
    corr_by_page = collections.defaultdict(list)
    for page, old, new in CORRECTIONS:
        corr_by_page[page].append((mask_links(old), mask_links(new)))
        if new not in pages.get(page, ""):
            failures.append(f"{page}: the declared correction is not on the page: {new[:60]}…")
    n_sections = n_numbers = 0
    for path, rev, keep_intro in (("docs/RESULTS.md", OLD_RESULTS, True), ("docs/PROTOCOL.md", OLD_PROTOCOL, False)):
        for line, sec in sections(git_show(rev, path), keep_intro):
            n_sections += 1
            m = mask_links(sec)
            homes = [p for p, t in masked.items() if m in t]
            if not homes:
                for p, pairs in corr_by_page.items():
                    fixed = m
                    for o, n in pairs:
                        fixed = fixed.replace(o, n)
                    if fixed != m and fixed in masked[p]:
                        homes = [p]
            if len(homes) != 1:
                best = max(masked, key=lambda p: masked[p].count(m.split("\n")[0]))
                why = "is on several pages" if homes else first_difference(m, masked[best])
                failures.append(f"{path}@{rev}:{line}: section not moved verbatim to {best}: {why}")
                continue
            if path == "docs/RESULTS.md":
                want = collections.Counter(numbers(sec))
                have = collections.Counter(numbers(pages[homes[0]]))
                n_numbers += sum(want.values())
                for num, k in (want - have).items():
                    failures.append(f"{path}@{rev}:{line}: number {num} ({k}×) missing from {homes[0]}")
    return n_sections, n_numbers


def resolve(target, base):
    p = target.split("#")[0]
    if not p or re.match(r"^[a-z]+:", p):
        return None
    full = os.path.normpath(os.path.join(os.path.dirname(base), p))
    if full in BLIND:
        return None
    return full if os.path.isfile(os.path.join(ROOT, full)) and not full.endswith(".png") else None


def source_numbers(paths, cache={}):
    out = set()
    for p in paths:
        if p not in cache:
            cache[p] = set(numbers(open(os.path.join(ROOT, p), encoding="utf-8", errors="replace").read()))
        out |= cache[p]
    return out


def check_answer():
    text = open(os.path.join(ROOT, ANSWER), encoding="utf-8").read()
    lines = text.split("\n")
    blocks, cur, fence = [], [], False   # blocks: [(first line, [lines], section index)]
    section = 0
    for i, line in enumerate(lines + [""]):
        if line.lstrip().startswith("```"):
            fence = not fence
        starts_item = line.startswith("- ") or line.startswith("| ")
        if not line.strip() or HEADING.match(line) or starts_item or fence:
            if cur:
                blocks.append((cur[0][0], [l for _, l in cur], section))
                cur = []
            if HEADING.match(line):
                section += 1
                continue
            if not line.strip() or fence:
                continue
        cur.append((i + 1, line))
    cites = collections.defaultdict(set)
    for first, bl, sec in blocks:
        for t in LINK_TARGET.findall("\n".join(bl)):
            r = resolve(t, ANSWER)
            if r:
                cites[sec].add(r)
    n = 0
    for first, bl, sec in blocks:
        body = "\n".join(bl)
        if re.match(r"^\|[-| ]+\|$", body):
            continue
        own = {r for r in (resolve(t, ANSWER) for t in LINK_TARGET.findall(body)) if r}
        have = source_numbers(own or cites[sec])
        for num in numbers(body):
            n += 1
            if num not in have:
                failures.append(f"{ANSWER}:{first}: number {num} is in none of the files it cites "
                                f"({', '.join(sorted(own or cites[sec])) or 'none'})")
    return n


def check_corrections():
    rows = list(csv.DictReader(open(os.path.join(ROOT, "docs/results/protocol_v3/runs.csv"))))
    t1 = [r for r in rows if r["map"] == "t_map_1_v2"]
    er = {r["seed"]: float(r["success_200000"]) for r in t1 if r["arm"] == "S: ER"}
    low = {s: v for s, v in er.items() if v < 0.99}
    if len(er) != 20 or low != {"1019": 0.97}:
        failures.append(f"protocol_v3/runs.csv: S: ER on t_map_1_v2 at 200k is not as corrected: {low}")
    hover = collections.Counter(r["arm"] for r in t1 if r["end_state"] == "survives without arriving")
    want = {"S: frozen MN": 3, "S: random MN": 2, "S: cost-to-go": 2, "S: fine-tuned MN": 1}
    got = {a: hover.get(a, 0) for a in want}
    if got != want or hover.get("S: oracle", 0) or hover.get("S: ER", 0):
        failures.append(f"protocol_v3/runs.csv: the hovering runs on t_map_1_v2 are not as corrected: {dict(hover)}")


def main():
    pages = study_pages()
    n_sections, n_old = check_moved(pages)
    n_answer = check_answer()
    check_corrections()
    for f in failures:
        print(f)
    print(f"check_numbers: {n_sections} old sections on {len(pages)} study pages, {n_old} numbers of the old "
          f"RESULTS.md, {n_answer} numbers of the answer page, {len(CORRECTIONS)} corrections: "
          f"{len(failures)} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
