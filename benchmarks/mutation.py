"""The mutation campaign's report: score per package, every survivor with its file, line
and change, and the equivalent mutants with their arguments (`make mutation` writes it as
docs/mutation-run.md, beside the benchmark run).

Reads what `mutmut run` left in mutants/ (each module's .meta: the exit code of each mutant's
tests) and asks mutmut for each survivor's diff. A mutant counts as killed when its tests fail
or time out, as not killed when they pass or when no selected test reaches it; one listed in
benchmarks/mutation_equivalent.toml is equivalent (no test can tell it from the code) and is
left out of the score, its reason printed beside it.

With `--sample N` it prints instead the names of N mutants drawn at random from each package
(all of a smaller one), for `make mutation MUTATION_SAMPLE=N`: a package's score on its sample
estimates its score over all its mutants, with a 95 % Wilson interval, and the score over all
packages weighs each package's estimate by its number of mutants.
"""

from __future__ import annotations

import argparse
import ast
import json
import math
import os
import platform
import random
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from collections import Counter, defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EQUIVALENT = Path(__file__).with_name("mutation_equivalent.toml")
# survivors of mutmut's selection to run against tests it did not select (the stats give a
# cached derivation only the test that computed it first), and the results of those runs
RECHECK = Path(__file__).with_name("mutation_recheck.toml")
RECHECKED = ROOT / "build" / "mutation-recheck.json"
# a mutant whose tests could not run (the package no longer imports: mutmut's "suspicious",
# an exception out of pytest) is caught as surely as one whose tests fail
KILLED = ("killed", "timeout", "segfault", "suspicious", "killed on recheck")
NOT_KILLED = ("survived", "no tests")
HUNK = re.compile(r"^@@ -(\d+)")
Z95 = 1.959964  # the standard normal's 97.5 % quantile: two-sided 95 % intervals


def statuses(mutants: Path) -> dict[str, str]:
    """mutant name -> mutmut's status, for every mutant of every module."""
    from mutmut.stats import status_by_exit_code

    found = {}
    for meta in sorted(mutants.rglob("*.py.meta")):
        codes = json.loads(meta.read_text()).get("exit_code_by_key", {})
        found |= {name: status_by_exit_code[code] for name, code in codes.items()}
    return found


def package_of(name: str) -> str:
    """hovercraft_codegen.verification.sampled.x_f__mutmut_1 -> verification."""
    return name.split(".")[1]


def function_of(name: str) -> str:
    """mutmut's mangled function of a mutant (`x_f`, `xǁClassǁmethod`)."""
    return name.split("__mutmut_")[0].rsplit(".", 1)[1]


def module_of(name: str) -> str:
    return name.split("__mutmut_")[0].rsplit(".", 1)[0]


def function_line(path: Path, mangled: str) -> int:
    """The line of `def` of mutmut's mangled function (x_f, xǁClassǁmethod) in `path`."""
    parts = mangled.split("ǁ")[1:] if "ǁ" in mangled else [mangled.removeprefix("x_")]
    tree = ast.parse(path.read_text())
    scope: list = tree.body
    for part in parts:
        for node in scope:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) \
                    and node.name == part:
                scope, line = node.body, node.lineno
                break
        else:
            return 0
    return line


def change(name: str) -> tuple[str, int, str]:
    """The survivor's file, line and change (`old` → `new`) from mutmut's diff."""
    from mutmut.__main__ import find_mutant, get_diff_for_mutant

    found = find_mutant(name)
    diff = get_diff_for_mutant(name, path=found.path).splitlines()
    source = Path(str(found.path)).relative_to(Path.cwd() / "mutants") \
        if Path(str(found.path)).is_absolute() else Path(str(found.path))
    mangled = function_of(name)
    start = function_line(ROOT / source, mangled)
    offset, old, new = 0, [], []
    for text in diff:
        hunk = HUNK.match(text)
        if hunk:
            offset = int(hunk.group(1))
        elif text.startswith("-") and not text.startswith("---"):
            old.append(text[1:].strip())
        elif text.startswith("+") and not text.startswith("+++"):
            new.append(text[1:].strip())
        elif not old and text.startswith(" "):
            offset += 1
    line = start + offset - 1 if start else 0
    return str(source), line, f"`{' '.join(old)}` → `{' '.join(new)}`"


def recheck_runs() -> dict[str, dict]:
    """The survivors' recheck runs on record: name -> tests and exit code."""
    return json.loads(RECHECKED.read_text()) if RECHECKED.is_file() else {}


def killed_by(run: dict) -> bool:
    """Whether a recheck run killed its mutant: its tests failed or could not run (pytest's
    0 is a pass, 5 no test collected)."""
    return run["exit"] not in (0, 5)


def rechecked(found: dict[str, str]) -> dict[str, str]:
    """The statuses with each survivor that failed its recheck counted as killed on recheck."""
    runs = recheck_runs()
    return found | {name: "killed on recheck" for name, run in runs.items()
                    if found.get(name) in NOT_KILLED and killed_by(run)}


def recheck(found: dict[str, str]) -> dict[str, dict]:
    """Run each survivor listed in mutation_recheck.toml against its tests (the checkout's),
    in mutants/ with the mutant selected (MUTANT_UNDER_TEST) and a cache of its own (again
    only where an earlier recheck with the same tests did not kill it); the exit codes."""
    listed = tomllib.loads(RECHECK.read_text()) if RECHECK.is_file() else {}
    runs = recheck_runs()
    # the tests as the checkout has them now, over mutmut's copy taken when the run began:
    # those written for its survivors come after it (mutmut mutates none of them)
    shutil.copytree(ROOT / "tests", ROOT / "mutants" / "tests", dirs_exist_ok=True)
    for name, tests in sorted(listed.items()):
        done = runs.get(name)
        if found.get(name) not in NOT_KILLED or (done and done["tests"] == tests
                                                  and killed_by(done)):
            continue  # killed by mutmut, or already on an earlier recheck with these tests
        with tempfile.TemporaryDirectory() as cache:
            env = os.environ | {"MUTANT_UNDER_TEST": name, "HOVERCRAFT_CODEGEN_CACHE": cache}
            result = subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider",
                                     "-q", "-x", *tests], cwd=ROOT / "mutants", env=env,
                                    capture_output=True, text=True)
        runs[name] = {"tests": tests, "exit": result.returncode}
        print(f"{name}: exit {result.returncode} ({' '.join(tests)})")
    RECHECKED.parent.mkdir(exist_ok=True)
    RECHECKED.write_text(json.dumps(runs, indent=1))
    return runs


def removed(found: dict[str, str]) -> dict[str, str]:
    """The statuses with each survivor whose function is no longer in the source (code
    removed since the run) marked removed: left out of the score, as the equivalent ones."""
    gone = {}
    for name, status in found.items():
        if status in NOT_KILLED:
            module = module_of(name)
            path = ROOT / Path(*module.split(".")).with_suffix(".py")
            if not path.exists():
                path = path.with_suffix("") / "__init__.py"
            mangled = function_of(name)
            if not path.exists() or not function_line(path, mangled):
                gone[name] = "removed"
    return found | gone


def tally(found: dict[str, str], equivalent: dict[str, str]) -> dict[str, Counter]:
    """Counts per package: generated, each status, equivalent."""
    counts: dict[str, Counter] = defaultdict(Counter)
    for name, status in found.items():
        package = package_of(name)
        counts[package]["generated"] += 1
        counts[package]["equivalent" if name in equivalent and status in NOT_KILLED else status] += 1
    return counts


def killed_of(counts: Counter) -> tuple[int, int]:
    """(killed, tested): the score's numerator and denominator, equivalents left out."""
    killed = sum(counts[s] for s in KILLED)
    return killed, killed + sum(counts[s] for s in NOT_KILLED)


def wilson(killed: int, tested: int) -> tuple[float, float]:
    """The 95 % Wilson score interval of a proportion killed / tested."""
    return wilson_at(killed / tested, tested)


def wilson_at(p: float, n: float) -> tuple[float, float]:
    """The 95 % Wilson score interval of a proportion p estimated from n (a sample size, or
    an effective one)."""
    centre = (p + Z95**2 / (2 * n)) / (1 + Z95**2 / n)
    half = Z95 * math.sqrt(p * (1 - p) / n + Z95**2 / (4 * n * n)) / (1 + Z95**2 / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def score(counts: Counter) -> str:
    """The package's score on the mutants checked, with its interval when they are a sample."""
    killed, tested = killed_of(counts)
    if not tested:
        return "—"
    text = f"{100 * killed / tested:.1f}%"
    if counts["not checked"]:
        low, high = wilson(killed, tested)
        text += f" ({100 * low:.1f}-{100 * high:.1f}%)"
    return text


def weighted_score(counts: dict[str, Counter]) -> str:
    """The score over all packages: each package's score weighted by its share of the
    mutants (a stratified estimate), with the 95 % Wilson interval at its effective sample
    size (Korn and Graubard): p(1 − p) / variance, at most the mutants checked; where every
    package's sample is all killed (or none), the variance is nil and the size is the
    weights' (Kish's 1 / Σ w²/n), so that a sample without survivors is not read as certain."""
    sizes = {p: c["generated"] - c["equivalent"] for p, c in counts.items() if killed_of(c)[1]}
    if not sizes:
        return "—"
    total = sum(sizes.values())
    estimate = variance = kish = checked = 0.0
    for package, size in sizes.items():
        killed, tested = killed_of(counts[package])
        p, w = killed / tested, size / total
        estimate += w * p
        variance += w * w * p * (1 - p) / tested
        kish += w * w / tested
        checked += tested
    n = min(checked, estimate * (1 - estimate) / variance if variance > 0 else 1 / kish)
    low, high = wilson_at(estimate, n)
    return f"{100 * estimate:.1f}% ({100 * low:.1f}-{100 * high:.1f}%)"


def sample(names: list[str], per_package: int, seed: int) -> list[str]:
    """`per_package` mutant names drawn at random from each package (all of a smaller one)."""
    rng = random.Random(seed)
    by_package: dict[str, list[str]] = defaultdict(list)
    for name in sorted(names):
        by_package[package_of(name)].append(name)
    return [name for package in sorted(by_package)
            for name in sorted(rng.sample(by_package[package],
                                          min(per_package, len(by_package[package]))))]


def table(counts: dict[str, Counter]) -> list[str]:
    rows = ["| package | mutants | checked | killed | of which timed out | of which crashed "
            "| of which on recheck | survived | no test reaches | equivalent | code removed "
            "| not checked | score |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    total: Counter = Counter()
    for package in sorted(counts):
        total.update(counts[package])
    for package, c in [*sorted(counts.items()), ("**all**", total)]:
        checked = c["generated"] - c["not checked"]
        rows.append(f"| {package} | {c['generated']} | {checked} | "
                    f"{sum(c[s] for s in KILLED)} | {c['timeout']} | "
                    f"{c['suspicious'] + c['segfault']} | {c['killed on recheck']} | "
                    f"{c['survived']} | {c['no tests']} | "
                    f"{c['equivalent']} | {c['removed']} | {c['not checked']} | "
                    f"{weighted_score(counts) if package == '**all**' and c['not checked'] else score(c)} |")
    return rows


def survivors(found: dict[str, str], equivalent: dict[str, str]) -> list[str]:
    """Every mutant mutmut's selection did not kill: survived, reached by no test, or killed
    only on recheck (with the tests that killed it)."""
    runs = recheck_runs()
    rows = ["| mutant | file:line | change | status |", "|---|---|---|---|"]
    for name in sorted(n for n, s in found.items()
                       if s in NOT_KILLED or s in ("killed on recheck", "removed")):
        path, line, what = change(name)
        note = (f"equivalent: {equivalent[name]}" if name in equivalent and found[name] in NOT_KILLED
                else f"killed on recheck by {', '.join(runs[name]['tests'])}"
                if found[name] == "killed on recheck"
                else "its function is no longer in the source: removed since the run"
                if found[name] == "removed" else found[name])
        rows.append(f"| `{name.split('.', 1)[1]}` | {path}:{line} | {what.replace('|', '∣')} | "
                    f"{note.replace('|', '∣')} |")
    return rows if len(rows) > 2 else ["None among the mutants checked."]


def selection() -> str:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mutmut"]
    return shlex.join(config["pytest_add_cli_args"] + config["pytest_add_cli_args_test_selection"])


def drawn(found: dict[str, str], per_package: int, seed: int) -> str:
    """The page's line on the sample: how it was drawn, and how many of it were checked."""
    names = sample(list(found), per_package, seed)
    checked = sum(found[n] != "not checked" for n in names)
    return (f"- the sample: {per_package} mutants drawn at random from each package, seed {seed} "
            f"(`make mutation MUTATION_SAMPLE={per_package} MUTATION_SEED={seed}`); "
            f"{checked} of its {len(names)} checked")


def page(found: dict[str, str], equivalent: dict[str, str], seconds: float | None,
         sampled: str | None = None) -> str:
    counts = tally(found, equivalent)
    checked = sorted({package_of(n) for n, s in found.items() if s != "not checked"})
    wall = f"{seconds / 60:.1f} min" if seconds else "not measured"
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return "\n".join([
        "# Mutation run", "",
        "Written by `benchmarks/mutation.py --page` after `make mutation` (mutmut 3; how it runs "
        "and how each mutant gets its own cache: [Testing](testing.md)). Killed: the tests fail, "
        "time out, or cannot run (the mutant breaks the package's import). The score is "
        "killed / (killed + survived + no test reaches), the equivalent mutants left out. Where "
        "a package's mutants checked are a random sample (`make mutation MUTATION_SAMPLE=N`), "
        "its score is the sample's, with its 95 % Wilson interval, and the score of all is "
        "each package's weighted by its number of mutants, with its 95 % Wilson interval at the "
        "estimate's effective sample size.", "",
        f"- date: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; machine: "
        f"{platform.machine()}, {os.cpu_count()} cores, load {load:.1f} when written",
        f"- the tests of each mutant: those of `pytest {selection()}` that reach its function "
        "(mutmut's stats run)",
        f"- packages with mutants checked: {', '.join(checked) or 'none'}; "
        f"mutants checked: {sum(s != 'not checked' for s in found.values())} of {len(found)}; "
        f"wall time of the runs: {wall}", *([sampled] if sampled else []), "",
        "## Score per package", "", *table(counts), "",
        "## Survivors", "", *survivors(found, equivalent), ""])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--page", type=Path, metavar="FILE.md", help="write the report there")
    parser.add_argument("--seconds", type=float, help="the campaign's wall time")
    parser.add_argument("--sample", type=int, metavar="N",
                        help="print N mutant names drawn from each package, and stop")
    parser.add_argument("--seed", type=int, default=0, help="the sample's seed (0)")
    parser.add_argument("--sampled", type=int, metavar="N",
                        help="the run checked a sample of N per package drawn with --seed: "
                             "the page says so, and how many of it were checked")
    parser.add_argument("--recheck", action="store_true",
                        help="run the survivors listed in mutation_recheck.toml against their tests")
    args = parser.parse_args()
    os.chdir(ROOT)
    if args.sample is not None:
        print("\n".join(sample(list(statuses(ROOT / "mutants")), args.sample, args.seed)))
        return
    equivalent = tomllib.loads(EQUIVALENT.read_text()) if EQUIVALENT.is_file() else {}
    found = statuses(ROOT / "mutants")
    if args.recheck:
        recheck(found)
    sampled = drawn(found, args.sampled, args.seed) if args.sampled else None
    text = page(removed(rechecked(found)), equivalent, args.seconds, sampled)
    if args.page is not None:
        args.page.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
